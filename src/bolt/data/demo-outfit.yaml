# Bolt outfit file: garment files, their layers and source bodies (docs/outfit.md)
name: demo
garments:
- file: demo-trousers.bolt.json
  layer: 0
  source: female-average
- file: demo-t-shirt.bolt.json
  layer: 1
  source: female-average
- file: demo-hi-vis-vest.bolt.json
  layer: 2
  source: female-average
