"""The demo's ``index.html``: per character its renders, a metrics table, the refit pattern
SVGs and links to the GLB, USD and report.  Plain HTML with relative links: it opens from disk."""

from __future__ import annotations

import html
from pathlib import Path


def _metrics_rows(report: dict) -> str:
    rows = []
    for name, g in report.get("garments", {}).items():
        d = g.get("drape")
        if d is None:
            rows.append(f"<tr><td>{html.escape(name)}</td><td colspan='8'>not draped</td></tr>")
            continue
        pen = d["penetration"]
        lower = sum(d["lower_layer_intersections"].values())
        strain = d.get("strain_vs_source", d["strain"])
        px = g.get("proxy", {})
        rows.append(
            "<tr>" + "".join(f"<td>{c}</td>" for c in (
                html.escape(name), d["vertices"], f"{pen['count']} ({pen['max_depth_m'] * 1000:.1f} mm)",
                f"{d['self_intersections']} ({d.get('self_intersections_source', '?')} in source, "
                f"{d.get('self_intersections_proxy', '?')} simulated)", lower, f"{d['seam_gap_max_m'] * 1000:.1f}",
                f"{strain['stretch_max_p95']:.3f}", f"{d['simulation']['steps']}"
                + ("" if d["simulation"]["settled"] else " (not settled)"),
                px.get("removed_vertices", 0),
            )) + "</tr>")
    return "\n".join(rows)


def _stage_line(report: dict) -> str:
    parts = []
    for stage, entry in report.get("stages", {}).items():
        text = f"{stage} {entry['seconds']:.1f} s"
        if entry.get("warnings"):
            tip = html.escape("; ".join(entry["warnings"]))
            text += f" <span class='warn' title='{tip}'>⚠{len(entry['warnings'])}</span>"
        if entry.get("error"):
            text += f" <span class='err'>failed: {html.escape(entry['error']['message'][:200])}</span>"
        parts.append(text)
    return " · ".join(parts)


def _quality_line(report: dict) -> str:
    """Pass/fail of one character: the gates it broke, or the stage that failed."""
    q = report.get("quality")
    if report.get("status") == "ok":
        n = q["attempts"] if q else 1
        return f"<p class='ok'>quality gates passed ({n} attempt{'s' * (n > 1)})</p>"
    if report.get("failed_stage") == "gates" and q:
        fails = "; ".join(html.escape(f) for f in q["failures"])
        return f"<p class='err'>FAILED the quality gates after {q['attempts']} attempts: {fails}</p>"
    return f"<p class='err'>FAILED at stage {html.escape(str(report.get('failed_stage')))}: see report.json</p>"


def _pass_rate(reports: dict) -> str:
    passed = sum(r.get("status") == "ok" for r in reports.values())
    rate = 100 * passed / max(1, len(reports))
    return f"{passed} of {len(reports)} characters passed the quality gates ({rate:.0f} %)."


def write_gallery(out: Path, outfit_name: str, items, reports: dict, *, config, seconds: float, stages,
                  source_renders: dict[str, str] | None = None) -> Path:
    """Write ``out/index.html`` for the characters in ``reports`` ({target name: report.json});
    ``source_renders`` (view → relative PNG path) shows the source outfit first."""
    from ..io import write_text_atomic

    sections = []
    if source_renders:
        imgs = "".join(f"<img src='{html.escape(p)}' alt='{html.escape(v)}'>" for v, p in source_renders.items())
        sections.append(f"<section><h2>source: {html.escape(items[0].source_spec)} <small>the outfit as "
                        f"authored (sewn), fitted below to each target</small></h2><div class='renders'>{imgs}"
                        "</div></section>")
    for title, report in reports.items():
        name = report.get("_folder", title)  # a failed character's files are in <name>.failed/
        files = report.get("files", {})
        renders = "".join(f"<img src='{html.escape(name)}/{html.escape(p)}' alt='{html.escape(v)}'>"
                          for v, p in files.get("renders", {}).items())
        patterns = "".join(
            f"<figure><a href='{name}/{p['svg']}'><img class='pattern' src='{name}/{p['svg']}'></a>"
            f"<figcaption>{html.escape(g)}: <a href='{name}/{p['svg']}'>SVG</a> · <a href='{name}/{p['dxf']}'>"
            f"DXF-AAMA</a> · <a href='{name}/{p['json']}'>JSON</a></figcaption></figure>"
            for g, p in files.get("patterns", {}).items())
        links = []
        if "glb" in files:
            links.append(f"<a href='{name}/{files['glb']}'>character.glb</a>")
        if "usd" in files:
            links.append(f"<a href='{name}/{files['usd']}'>{files['usd']}</a>")
        links.append(f"<a href='{name}/report.json'>report.json</a>")
        m = report.get("target_measurements", {})
        meas = ", ".join(f"{k} {v:.2f}" for k, v in m.items() if k in ("height", "bust", "waist", "hips", "bmi"))
        status = _quality_line(report)
        sections.append(f"""
<section>
<h2>{html.escape(title)} <small>{html.escape(meas)}</small></h2>
{status}
<div class='renders'>{renders}</div>
<table>
<tr><th>garment</th><th>vertices</th><th>inside body</th><th>self-intersections</th>
<th>lower-layer intersections</th><th>seam gap [mm]</th><th>stretch p95 vs source</th><th>drape steps</th>
<th>proxy-restored vertices</th></tr>
{_metrics_rows(report)}
</table>
<p class='stages'>{_stage_line(report)}</p>
<p>{' · '.join(links)}</p>
<div class='patterns'>{patterns}</div>
</section>""")
    garments = ", ".join(f"{html.escape(i.garment.name)} (layer {i.garment.layer}, {i.garment.vertex_count} "
                         f"vertices, on {html.escape(i.source_spec)})" for i in items)
    page = f"""<!DOCTYPE html>
<html lang='en'><head><meta charset='utf-8'><title>Bolt demo: {html.escape(outfit_name)}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em; color: #222; }}
section {{ border-top: 1px solid #ccc; padding-top: 1em; margin-top: 1.5em; }}
.renders img {{ height: 420px; margin-right: 4px; }}
img.pattern {{ width: 260px; border: 1px solid #ddd; background: white; }}
.patterns {{ display: flex; flex-wrap: wrap; gap: 12px; }}
figure {{ margin: 0; }}
table {{ border-collapse: collapse; margin: 0.6em 0; }}
td, th {{ border: 1px solid #ccc; padding: 3px 8px; text-align: right; }}
td:first-child {{ text-align: left; }}
.warn {{ color: #b07000; cursor: help; }} .err {{ color: #b00000; }} .ok {{ color: #2a7a2a; }}
small {{ color: #666; font-weight: normal; }} .stages {{ color: #555; font-size: 90%; }}
</style></head><body>
<h1>Bolt demo: outfit {html.escape(outfit_name)} on {len(reports)} bodies</h1>
<p>{_pass_rate(reports)}</p>
<p>Outfit: {garments}. Stages: {' → '.join(stages)}. Transfer cell {config.transfer.cell_size * 100:.1f} cm,
up to {config.drape.cloth.max_steps} drape steps per layer. Total {seconds:.0f} s.</p>
{''.join(sections)}
</body></html>
"""
    path = Path(out) / "index.html"
    write_text_atomic(path, page)
    return path
