"""Sew the demo's source outfit onto the built-in source body and write it as package data.

    python -m bolt.pipeline.make_demo_outfit [--edge-length 0.025] [--out src/bolt/data]

Writes ``demo-<garment>.bolt.json`` per garment, ``demo-outfit.yaml`` (the OUTFIT file the demo
fits) and ``demo-sewing.json`` (each garment's sewing report: penetration, seam gap, strain).
Run it again after a change to the garment library or the sewing; ``bolt demo`` only reads the
files.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import click

#: The demo outfit: (library garment, layer in the outfit).  The vest's reflective straps are
#: decorative panels, so the demo exercises the semantic proxy (§6).
DEMO_GARMENTS = (("trousers", 0), ("t-shirt", 1), ("hi-vis-vest", 2))
DEMO_SOURCE = "female-average"
DEFAULT_EDGE = 0.025


@click.command()
@click.option("--edge-length", default=DEFAULT_EDGE, show_default=True, help="Mesh edge length [m].")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path(__file__).resolve().parent.parent / "data", show_default=True)
def main(edge_length: float, out: Path) -> None:
    import dataclasses

    from ..bodies import make_preset
    from ..io import write_garment, write_text_atomic
    from ..patterns import build_pattern
    from ..patterns.sew import sew_pattern
    from .outfit import OutfitEntry, OutfitSpec, write_outfit

    body = make_preset(DEMO_SOURCE)
    out.mkdir(parents=True, exist_ok=True)
    entries, reports = [], {}
    for name, layer in DEMO_GARMENTS:
        t0 = time.perf_counter()
        sewn = sew_pattern(build_pattern(name, body), body, edge_length=edge_length)
        garment = dataclasses.replace(sewn.garment, layer=layer, file=None)
        file = f"demo-{name}.bolt.json"
        write_garment(out / file, garment)
        entries.append(OutfitEntry(file=file, layer=layer, source=DEMO_SOURCE))
        reports[name] = {"edge_length_m": edge_length, "seconds": round(time.perf_counter() - t0, 2),
                         "vertices": garment.vertex_count, **sewn.report}
        click.echo(f"{name}: {garment.vertex_count} vertices, {time.perf_counter() - t0:.1f} s, "
                   f"inside body {sewn.report['penetration']['count']}, "
                   f"seam gap {sewn.report['seam_gap_max_m'] * 1000:.1f} mm")
    write_outfit(out / "demo-outfit.yaml", OutfitSpec(name="demo", garments=tuple(entries)))
    write_text_atomic(out / "demo-sewing.json", json.dumps(reports, indent=1, default=str))
    click.echo(f"wrote {len(entries)} garments, demo-outfit.yaml and demo-sewing.json to {out}/")


if __name__ == "__main__":
    main()
