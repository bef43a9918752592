"""The ``bolt`` command.  Thin: parses options and calls the packages.

Exit codes:
    0  success
    1  internal error (a bug: please report it with the traceback)
    2  usage error (unknown command or option)
    3  bad input (a file, a preset or a parameter Bolt refuses; the message says how to fix it)
    4  output could not be written
    5  a batch finished, but some of its jobs were quarantined (see its report)
    6  a character was fitted but fails its quality gates after the retry ladder (it is in
       OUT.failed/, not in OUT; see docs/quality.md)
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from .cli_args import EXIT_INPUT, EXIT_OUTPUT  # noqa: F401  (the codes the commands exit with)

EXIT_OK, EXIT_INTERNAL, EXIT_USAGE = 0, 1, 2


def _parse_pairs(values: tuple[str, ...], what: str) -> dict[str, float]:
    out = {}
    for item in values:
        key, sep, value = item.partition("=")
        try:
            if not sep:
                raise ValueError
            out[key.strip()] = float(value)
        except ValueError:
            raise click.UsageError(f"{what} {item!r} must look like key=value with a number") from None
    return out


class _BoltGroup(click.Group):
    """Turns Bolt's typed errors into one-line messages and documented exit codes."""

    def invoke(self, ctx):
        from .cli_args import run_reporting_errors

        return run_reporting_errors(super().invoke, ctx)


@click.group(cls=_BoltGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="bolt-cloth", prog_name="bolt")
def main() -> None:
    """Bolt clothes virtual characters at scale.

    \b
    Exit codes: 0 ok, 1 internal error, 2 usage error, 3 bad input, 4 output not written,
    5 batch finished with quarantined jobs, 6 quality gates failed.
    """
    _quiet_warp()


def _quiet_warp() -> None:
    """Keep Warp's start-up banner and per-module load lines out of the command's output."""
    import logging

    import warp as wp

    wp.config.log_level = logging.WARNING
    wp.config.verbose = False


@main.command()
@click.argument("preset", required=False)
@click.option("--list", "list_", is_flag=True, help="List the preset bodies and exit.")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), help="Output .glb (rigged) or .obj file.")
@click.option("--phenotype", multiple=True, metavar="KEY=VALUE",
              help="Anny phenotype value in [0, 1] (gender, age, muscle, weight, height, proportions); repeatable.")
@click.option("--local-change", multiple=True, metavar="KEY=VALUE", help="Anny local change in [-1, 1]; repeatable.")
@click.option("--influences", type=click.Choice(["4", "8"]), default="4", show_default=True,
              help="Skin influences per vertex in the GLB.")
@click.option("--png", type=click.Path(dir_okay=False, path_type=Path), help="Also write a front render.")
def body(preset, list_, out, phenotype, local_change, influences, png):
    """Make a body from a PRESET (or from --phenotype values) and write it."""
    from .bodies import PRESETS

    if list_:
        width = max(len(n) for n in PRESETS)
        for name, p in PRESETS.items():
            click.echo(f"{name:<{width}}  {p.description}")
        return
    if out is None:
        raise click.UsageError("give --out FILE.glb (or --list)")
    if out.suffix.lower() not in (".glb", ".obj"):
        raise click.UsageError("--out must end in .glb or .obj")
    from .bodies import make_body
    from .bodies import preset as get_preset
    from .io import write_body_glb, write_body_obj

    pheno = _parse_pairs(phenotype, "--phenotype")
    changes = _parse_pairs(local_change, "--local-change")
    if preset:
        p = get_preset(preset)
        b = make_body({**p.phenotype, **pheno}, {**p.local_changes, **changes}, name=preset)
    elif pheno or changes:
        b = make_body(pheno, changes, name=out.stem)
    else:
        raise click.UsageError("give a PRESET (see --list) or --phenotype values")
    glb = out.suffix.lower() == ".glb"
    if glb:
        write_body_glb(out, b, max_influences=int(influences))
    else:
        write_body_obj(out, b)
    if png:
        from .render import BODY_COLOR, render, save_png

        save_png(png, render([(b.vertices, b.faces, BODY_COLOR)], view="front"))
    click.echo(f"wrote {out}")
    click.echo(_summary(b, influences_written=int(influences) if glb else 0))


@main.command()
@click.argument("body_file", metavar="BODY", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Output .glb: the body, rigged (its own rig kept, else the fitted Anny skeleton).")
@click.option("--fitted", type=click.Path(dir_okay=False, path_type=Path),
              help="Also write the registered Anny body (Anny's topology) to this .glb.")
@click.option("--png", type=click.Path(dir_okay=False, path_type=Path), help="Also write a front render of both.")
def register(body_file, out, fitted, png):
    """Fit Anny to a body mesh of any topology (a scan, another body model, an avatar) and write
    it rigged, with the fit's report (OUT.report.json).  Every command that takes a body does
    this itself for a body file that is not an Anny mesh."""
    from .bodies.register import register_body
    from .cli_args import load_body
    from .io import write_body_glb
    from .io.atomic import write_text_atomic

    for path in (out, fitted):
        if path is not None and path.suffix.lower() != ".glb":
            raise click.UsageError(f"{path} must end in .glb")
    given = load_body(str(body_file), register=False)
    reg = register_body(given)
    write_body_glb(out, reg.body)
    if fitted is not None:
        write_body_glb(fitted, reg.fitted)
    report_path = out.with_suffix(".report.json")
    write_text_atomic(report_path, json.dumps(reg.report, indent=2) + "\n")
    if png:
        import numpy as np

        from .render import BODY_COLOR, render, save_png

        shifted = reg.fitted.vertices + [float(np.ptp(given.vertices[:, 0])) + 0.2, 0.0, 0.0]
        save_png(png, render([(given.vertices, given.faces, BODY_COLOR), (shifted, reg.fitted.faces, (0.55, 0.6, 0.7))],
                             view="front"))
    there, back = reg.report["registered_to_given"], reg.report["given_to_registered"]
    seconds = reg.report["seconds"]["total"]
    click.echo(f"registered {body_file.name} ({reg.report['vertices']} vertices) in {seconds:.0f} s; "
               f"phenotype {', '.join(f'{k} {v:.2f}' for k, v in reg.phenotype.items())}")
    for region in ("body", "hands", "feet", "head"):
        click.echo(f"  {region:<5} surface to Anny mean {back[region]['mean'] * 1000:.1f} mm, p99 "
                   f"{back[region]['p99'] * 1000:.1f} mm; Anny to surface mean {there[region]['mean'] * 1000:.1f} mm, "
                   f"p99 {there[region]['p99'] * 1000:.1f} mm")
    click.echo(f"wrote {out}{', ' + str(fitted) if fitted else ''}, {report_path.name}")


def _summary(asset, *, influences_written: int | None = None) -> str:
    """A few lines describing a body or a garment.

    Args:
        influences_written: for a body just written, the skin influences per vertex the file
            holds (0: the file holds no rig, e.g. an OBJ); None describes the asset as it is
            (what ``bolt info`` read).
    """
    from .model import Body

    if isinstance(asset, Body):
        lines = [f"body {asset.name!r}: {asset.vertex_count} vertices, {len(asset.faces)} triangles, "
                 f"{'closed' if asset.is_closed else 'open'} surface"]
        if asset.skeleton is not None and asset.skin_weights is not None:
            slots = asset.skin_weights.shape[1]
            used = int((asset.skin_weights > 0).sum(axis=1).max())
            rig = f"  rig: {asset.skeleton.joint_count} joints, "
            if influences_written is None:
                lines.append(rig + f"{slots} influences per vertex (at most {used} non-zero)")
            elif influences_written == 0:
                lines.append(rig + "not written (the file holds the mesh only; write a .glb for the rig)")
            else:
                kept = min(used, influences_written)
                note = (f"the {influences_written} largest of up to {used} kept and renormalized"
                        if used > influences_written else f"at most {kept} non-zero")
                lines.append(rig + f"{influences_written} influences per vertex written ({note})")
        for repair in asset.provenance.get("repairs", ()):
            detail = repair.get("detail", repair) if isinstance(repair, dict) else repair
            lines.append(f"  repaired on loading: {detail}")
        m = dict(asset.measurements)
        if not m:
            lo, hi = asset.vertices.min(0), asset.vertices.max(0)
            m = {"height": float(hi[1] - lo[1])}
        for key, value in m.items():
            unit = {"volume": "m³", "mass": "kg", "bmi": "kg/m²"}.get(key, "m")
            lines.append(f"  {key:<15} {value:8.3f} {unit}")
        return "\n".join(lines)
    g = asset
    lines = [f"garment {g.name!r}: layer {g.layer}, {g.vertex_count} vertices, {len(g.triangles)} triangles, "
             f"{len(g.panels)} panels, {len(g.seams)} seams, {len(g.seam_groups)} seam groups"]
    for i, p in enumerate(g.panels):
        n = int((g.triangle_panel == i).sum())
        lines.append(f"  panel {p.name!r:<20} {p.label:<10} {p.fabric.name:<16} {n} triangles")
    return "\n".join(lines)


def _character(file: Path) -> tuple[dict, list] | None:
    """What a character file (a GLB with more than one mesh, or a USD written by Bolt) holds: the
    body and every garment with its vertices, triangles, skin influences and materials, and the
    meshes as (name, vertices, faces, RGBA or None) to draw, the body first; None for a GLB with
    one mesh (a body)."""
    import numpy as np

    from .model import FileFormatError

    if not file.is_file():
        raise FileFormatError("no such file", file=str(file), fix="check the path")
    if file.name.lower().endswith(".glb"):
        from .io import check_file_size
        from .io.glb import read_glb

        check_file_size(file, what="GLB file")
        scene = read_glb(file)
        if len(scene.meshes) < 2:
            return None
        joints = scene.skeleton.joint_count if scene.skeleton else 0
        meshes = [(m, list(m.group_names) or [m.name], _glb_parts(m)) for m in scene.meshes]
    else:
        from .io.usd import read_character_usd

        usd = read_character_usd(file)
        joints = len(usd.joint_names)
        # the body is the mesh outside /Character/Garments
        order = sorted(usd.meshes, key=lambda m: "/Garments/" in m.path)
        meshes = [(m, list(m.materials), [(m.faces[f], c) for f, c in zip(m.material_faces, m.material_colors)]
                   or [(m.faces, None)]) for m in order]

    def entry(m, materials=None) -> dict:
        used = 0 if m.weights is None else int((np.asarray(m.weights) > 0).sum(axis=1).max(initial=0))
        out = {"name": m.name, "vertices": len(m.vertices), "triangles": len(m.faces), "influences": used}
        return out if materials is None else {**out, "layer": m.layer, "materials": materials}

    (body, _, _), *worn = meshes
    summary = {"kind": "character", "file": str(file), "joints": joints, "body": entry(body),
               "garments": [entry(m, materials) for m, materials, _ in worn]}
    return summary, [(m.vertices, faces, color) for m, _, parts in meshes for faces, color in parts]


def _glb_parts(mesh) -> list[tuple]:
    """(faces, sRGB colour) of each material of a mesh read from a GLB."""
    if mesh.face_groups is None or not mesh.group_colors:
        return [(mesh.faces, tuple(mesh.color[:3]))]
    return [(mesh.faces[mesh.face_groups == g], tuple(c[:3])) for g, c in enumerate(mesh.group_colors)]


@main.command()
@click.argument("file", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("--png", type=click.Path(dir_okay=False, path_type=Path), help="Also render the asset (front view).")
def info(file, as_json, png):
    """Validate FILE and print a summary or the errors.

    \b
    FILE: a body (.glb, .obj), a garment (.bolt.json, .obj with pattern UVs) or a dressed
    character (a .glb with garments, or a .usd/.usda/.usdc written by bolt fit): a character
    lists its body and every garment (vertices, triangles, skin influences, materials), and
    --png renders it dressed.
    """
    from .io import load_asset
    from .model import Body

    found = _character(file) if file.name.lower().endswith((".glb", ".usd", ".usda", ".usdc")) else None
    if found is not None:
        character, meshes = found
        if png:
            from .render import GARMENT_COLOR, render, save_png

            save_png(png, render([(v, f, color or GARMENT_COLOR) for v, f, color in meshes], view="front"))
        if as_json:
            click.echo(json.dumps(character, indent=1))
        else:
            b = character["body"]
            click.echo(f"{file}: valid")
            click.echo(f"character: body {b['name']!r} ({b['vertices']} vertices, {b['triangles']} triangles, "
                       f"{character['joints']} joints, up to {b['influences']} influences), "
                       f"{len(character['garments'])} garments")
            for g in character["garments"]:
                layer = "layer ?" if g["layer"] is None else f"layer {g['layer']}"
                click.echo(f"  garment {g['name']!r:<16} {layer}, {g['vertices']:>6} vertices {g['triangles']:>6} "
                           f"triangles, up to {g['influences']} influences, "
                           f"materials: {', '.join(g['materials']) or '-'}")
        return
    asset = load_asset(file)
    if png:
        from .render import BODY_COLOR, GARMENT_COLOR, render, save_png

        faces = asset.faces if isinstance(asset, Body) else asset.triangles
        color = BODY_COLOR if isinstance(asset, Body) else GARMENT_COLOR
        save_png(png, render([(asset.vertices, faces, color)], view="front"))
    if as_json:
        if isinstance(asset, Body):
            d = {"kind": "body", "name": asset.name, "vertices": asset.vertex_count, "faces": len(asset.faces),
                 "closed": asset.is_closed, "joints": asset.skeleton.joint_count if asset.skeleton else 0,
                 "measurements": dict(asset.measurements)}
        else:
            d = {"kind": "garment", "name": asset.name, "layer": asset.layer, "vertices": asset.vertex_count,
                 "triangles": len(asset.triangles), "panels": [p.name for p in asset.panels],
                 "seams": len(asset.seams), "seam_groups": len(asset.seam_groups)}
        click.echo(json.dumps(d, indent=1))
    else:
        click.echo(f"{file}: valid")
        click.echo(_summary(asset))


@main.command()
@click.argument("file", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Output: .bolt.json, .obj or .usd/.usda/.usdc (DCC form) for a garment; .obj (or .glb for a "
                   "rigged body) for a body.")
@click.option("--dcc", is_flag=True,
              help="The garment OBJ (FILE or --out) is in the DCC form: points welded at seams, a UV per face "
                   "corner, as Marvelous Designer or CLO export it.")
@click.option("--mesh-only", is_flag=True,
              help="Write the mesh alone: a rigged body's OBJ without its rig, a garment's OBJ or USD without the "
                   "sidecar that keeps its seams, labels, fabrics and layer.")
def convert(file, out, dcc, mesh_only):
    """Validate FILE and write it in another format (nothing is written if FILE is bad).

    \b
    Nothing is dropped silently: a garment's OBJ gets a sidecar (NAME.bolt-sidecar.json) with its
    seams, panel labels, fabrics and layer, a garment's USD keeps them in the mesh's customData,
    and reading either back restores them; a rigged body is refused as OBJ (it holds no skeleton
    or skin) unless --mesh-only says to drop them. FILE may be a DCC garment (.usd/.usda/.usdc,
    or an .obj with --dcc): its seams come from the welded points.
    """
    from .io import (
        load_asset,
        write_body_glb,
        write_body_obj,
        write_garment,
        write_garment_obj,
    )
    from .model import Body, BoltInputError

    if file.name.lower().endswith((".usd", ".usda", ".usdc")) or (dcc and file.name.lower().endswith(".obj")):
        from .patterns.dcc import read_dcc_garment

        imported = read_dcc_garment(file)
        asset = imported.garment
        for note in imported.notes:
            click.echo(f"note: {note}")
    else:
        asset = load_asset(file)
    suffix = out.name.lower()
    if isinstance(asset, Body):
        if suffix.endswith(".glb"):
            write_body_glb(out, asset)
        elif suffix.endswith(".obj"):
            if asset.skeleton is not None and not mesh_only:
                raise BoltInputError(
                    f"an OBJ holds no rig: the body's skeleton ({asset.skeleton.joint_count} joints) and skin "
                    "weights would be lost", file=str(file), element=f"--out {out}",
                    fix="write .glb to keep the rig, or pass --mesh-only to write the mesh without it")
            write_body_obj(out, asset)
        else:
            raise click.UsageError("a body converts to .glb or .obj")
    else:
        if suffix.endswith(".json"):
            write_garment(out, asset)
        elif suffix.endswith((".obj", ".usd", ".usda", ".usdc")):
            from .io.obj import sidecar_path
            from .patterns.dcc import write_dcc_obj, write_dcc_usd

            if suffix.endswith(".obj"):
                (write_dcc_obj if dcc else write_garment_obj)(out, asset, sidecar=not mesh_only)
                if not mesh_only:
                    click.echo(f"wrote {sidecar_path(out)} (seams, labels, fabrics, layer)")
            else:
                # panels laid apart: a DCC tool's UV islands must not overlap
                write_dcc_usd(out, asset, layout=True, sidecar=not mesh_only)
        else:
            raise click.UsageError("a garment converts to .bolt.json, .obj or .usd/.usda/.usdc")
    click.echo(f"wrote {out}")


def _register_stage_commands() -> None:
    """Stage commands live beside their packages; the group only lists them."""
    from .batch.cli import command as batch_command
    from .drape.cli import command as drape_command
    from .patterns.sew import command as sew_command
    from .pipeline.cli import demo_command, fit_command
    from .rig.cli import command as rig_command
    from .transfer.cli import command as transfer_command
    from .transfer.refit_cli import command as refit_command

    main.add_command(batch_command, "batch")
    main.add_command(drape_command, "drape")
    main.add_command(fit_command, "fit")
    main.add_command(demo_command, "demo")
    main.add_command(sew_command, "sew")
    main.add_command(rig_command, "rig")
    main.add_command(refit_command, "refit")
    main.add_command(transfer_command, "transfer")


_register_stage_commands()

if __name__ == "__main__":
    main()
