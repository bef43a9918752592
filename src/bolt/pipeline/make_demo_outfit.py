"""Sew the demo's source outfit onto the built-in source body and write it as package data.

    python -m bolt.pipeline.make_demo_outfit [--edge-length 0.015] [--out src/bolt/data]

Each garment is sewn alone onto the body, then the three are draped together layer by layer
(the pipeline's progressive drape through the semantic proxy), so that the source outfit is a
layered one.  Writes ``demo-<garment>.bolt.json`` per garment, ``demo-outfit.yaml`` (the OUTFIT
file the demo fits) and ``demo-sewing.json`` (each garment's sewing and layered-drape reports:
penetration, intersections, seam gap, strain).
Run it again after a change to the garment library or the sewing; ``bolt demo`` only reads the
files, except at another ``--quality`` than the shipped one, where it sews the outfit at that
quality's edges first (:func:`make_demo_outfit`).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import click

from ..quality import DEFAULT_QUALITY, QUALITIES

#: The demo outfit: (library garment, layer in the outfit).  The vest's reflective straps are
#: decorative panels, so the demo exercises the semantic proxy (§6).
DEMO_GARMENTS = (("trousers", 0), ("t-shirt", 1), ("hi-vis-vest", 2))
DEMO_SOURCE = "female-average"
#: The shipped outfit's edges [m]: the default quality's (``standard``, 1.5 cm).
DEFAULT_EDGE = QUALITIES[DEFAULT_QUALITY].edge_length


def make_demo_outfit(edge_length: float, out: Path, echo=print) -> Path:
    """Sew the demo garments at ``edge_length`` [m] onto :data:`DEMO_SOURCE`, drape them together
    layer by layer and write them to ``out`` (each file atomically); returns the OUTFIT file
    ``out/demo-outfit.yaml``."""
    import dataclasses

    from ..bodies import make_preset
    from ..io import write_garment, write_text_atomic
    from ..patterns import build_pattern
    from ..patterns.sew import sew_pattern
    from ..proxy import make_proxy
    from .fit import FitConfig, drape_outfit
    from .outfit import OutfitEntry, OutfitSpec, write_outfit

    body = make_preset(DEMO_SOURCE)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sewn_garments, reports = [], {}
    for name, layer in DEMO_GARMENTS:
        t0 = time.perf_counter()
        sewn = sew_pattern(build_pattern(name, body), body, edge_length=edge_length)
        sewn_garments.append(dataclasses.replace(sewn.garment, layer=layer, file=None))
        reports[name] = {"edge_length_m": edge_length, "sew_seconds": round(time.perf_counter() - t0, 2),
                         "sewn": sewn.report}
    # each garment was sewn alone on the body: drape them together, layer by layer, so that the
    # shipped source outfit is a layered one (upper layers outside the lower ones)
    t0 = time.perf_counter()
    layered = drape_outfit(body, sewn_garments, [make_proxy(g) for g in sewn_garments], FitConfig().drape)
    drape_s = time.perf_counter() - t0
    entries = []
    for (name, layer), g, metrics in zip(DEMO_GARMENTS, layered.garments, layered.metrics):
        file = f"demo-{name}.bolt.json"
        write_garment(out / file, g)
        entries.append(OutfitEntry(file=file, layer=layer, source=DEMO_SOURCE))
        reports[name].update(vertices=g.vertex_count, layered_drape=metrics)
        echo(f"{name}: {g.vertex_count} vertices, sewn in {reports[name]['sew_seconds']:.1f} s; layered: "
             f"inside body {metrics['penetration']['count']}, lower-layer intersections "
             f"{sum(metrics['lower_layer_intersections'].values())}, "
             f"seam gap {metrics['seam_gap_max_m'] * 1000:.1f} mm")
    reports["layered_drape_seconds"] = round(drape_s, 2)
    write_outfit(out / "demo-outfit.yaml", OutfitSpec(name="demo", garments=tuple(entries)))
    write_text_atomic(out / "demo-sewing.json", json.dumps(reports, indent=1, default=str))
    echo(f"wrote {len(entries)} garments, demo-outfit.yaml and demo-sewing.json to {out}/")
    return out / "demo-outfit.yaml"


@click.command()
@click.option("--edge-length", default=DEFAULT_EDGE, show_default=True, help="Mesh edge length [m].")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path(__file__).resolve().parent.parent / "data", show_default=True)
def main(edge_length: float, out: Path) -> None:
    make_demo_outfit(edge_length, out, echo=click.echo)


if __name__ == "__main__":
    main()
