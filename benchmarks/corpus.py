"""GarmentCode corpus benchmark: every design of tests/data/garmentcode/corpus sewn onto bodies.

    .venv/bin/python benchmarks/corpus.py [--bodies female-average,male-average,obese-2]
        [--designs 01016,skirt] [--edge 0.015] [--timeout 600] [--jobs 1] [--sew KEY=VALUE,...] [--no-retry]
        [--out DIR]

Each body is built once (in this process) and handed to the designs by a pickle; each design is
imported (``read_garmentcode(spec, body=body)``), meshed, placed and sewn by
:func:`bolt.patterns.sew.sew_pattern` in its own subprocess, killed past ``--timeout`` seconds
(recorded as timed out; the limit covers the subprocess's start, about 5 s of imports).

Per design it prints: panels, vertices, seconds (``sew_pattern``: meshing, placement, sewing and
the metrics), cloth vertices inside the body and the deepest, cloth triangles crossed by the
body's, self-intersecting triangle pairs, cloth vertices on the floor, the largest seam gap,
whether the settling settled, how far the garment slid (the move of the opening it hangs from,
its highest: a waist or a neckline, a collar judged by the neckline it is sewn to, from where
the design's placement put it: the import puts a top's shoulder line at the body's neck joint
and a skirt's or pants' waist at the body's waist; measured along the body segment it sits on,
see bolt.metrics.gates; hems are left out, as they may drop while the cloth drapes), the
untangling's share of the sewing time, the drift check (the sewn garment let go from rest for
``--drift-steps`` more steps of the sewing's settling, 1 s at the default 30: the p99 of how far
its vertices move; a garment at rest does not move; reported, not a gate: the gate "settled" is
the sewing's stopping rule), and pass/fail against bolt.metrics.gates' gates (the ones
``bolt sew`` applies): 0 inside, 0 body crossings, 0 self-intersections, nothing on the floor,
seam gap <= 1 mm, settled, and the top opening within 3 cm of its placement. A design refused
with a typed error, by the import (:class:`bolt.model.BoltInputError`) or as too small for the
body (:class:`bolt.patterns.wearable.UnwearableError`, before any simulation), is reported as
``refused`` with its message, apart from the failures; a typed error raised later (meshing,
placement, sewing) is an ``error``. Then per body: the pass rate, the median and the largest
time.

``--sew key=value,...`` overrides bolt.drape.sewing.SewConfig for every design (e.g.
``closing_gravity=1.0``), to compare two settings on the same designs.

``--out DIR`` writes ``results.json``, ``results.csv``, ``renders/BODY/DESIGN.png`` (a front
view) and ``sheet_BODY.png`` per body: one small front render per design, failures framed in
red (a grey tile for a design with no render: refused, timed out, crashed).

The issue's targets: >= 38 of 40 clean on each body; median sewing time <= 30 s and none over
120 s at 1.5 cm on 2 cores.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import pickle
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "data" / "garmentcode" / "corpus"
DEFAULT_BODIES = "female-average,male-average,obese-2"
#: Short names of bolt.metrics.gates' gates in the tables.
GATE_NAMES = {"inside_body": "inside", "body_crossings": "body-x", "self_intersections": "self-x",
              "on_floor": "floor", "seam_gap": "gap", "opening_shift": "placement", "settled": "unsettled"}
TILE_HEIGHT = 260

# -- the per-design worker (a subprocess) ---------------------------------------------------------


def sew_config(overrides: str):
    """bolt.drape.sewing.SewConfig with ``key=value`` overrides (comma-separated; numbers, true /
    false or words), e.g. ``closing_gravity=1.0``, or ``cloth.key=value`` for its cloth settings
    (``cloth.settle_move=0.001``): two settings compared on the same designs."""
    import dataclasses

    from bolt.drape.sewing import SewConfig

    values, cloth = {}, {}
    words = {"true": True, "false": False}
    for item in filter(None, overrides.split(",")):
        key, _, text = item.partition("=")
        key = key.strip()
        into, key = (cloth, key[len("cloth."):]) if key.startswith("cloth.") else (values, key)
        try:
            into[key] = words[text.lower()] if text.lower() in words else float(text)
        except ValueError:
            into[key] = text
    config = dataclasses.replace(SewConfig(), **values)
    return dataclasses.replace(config, cloth=dataclasses.replace(config.cloth, **cloth)) if cloth else config


def work(spec: Path, body_pickle: Path, edge: float, result: Path, render: Path | None, sew: str = "",
         drift_steps: int = 0, retry: bool = True) -> None:
    """Import, sew and measure one design on the pickled body; write the record to ``result``.
    ``sew``: SewConfig overrides, ``key=value,...`` (see :func:`sew_config`); ``drift_steps``:
    the steps of the drift check (:func:`bolt.patterns.sew.drift_check`); ``retry``: sew a garment
    left tangled again (:data:`bolt.patterns.sew.SEW_RETRY`), or not."""
    t_start = time.perf_counter()
    import resource
    import traceback

    import numpy as np

    from bolt.metrics.gates import QualityGates, check_gates, hanging_opening_shift
    from bolt.model import BoltInputError
    from bolt.patterns import read_garmentcode
    from bolt.patterns.sew import SEW_RETRY, drift_check, sew_pattern

    with open(body_pickle, "rb") as fh:
        body = pickle.load(fh)
    rec: dict = {"status": "error", "stage": "import"}
    try:
        imported = read_garmentcode(spec, body=body)
        pattern = imported.pattern
        rec["panels"] = len(pattern.panels)
        rec["seams"] = len(pattern.seams)
        rec["stage"] = "sew"
        t0 = time.perf_counter()
        sewn = sew_pattern(pattern, body, edge_length=edge, config=sew_config(sew), retry=SEW_RETRY if retry else ())
        rec["seconds"] = round(time.perf_counter() - t0, 2)
        rep, g = sewn.report, sewn.garment
        sw = rep["sewing"]
        # where the design puts it: the opening it hangs from, placed against sewn
        shifts = hanging_opening_shift(sewn.placed, g, body)
        worst = shifts[0] if shifts else None
        rep = {**rep, "simulation": {"settled": bool(sw["settling"]["settled"])}}
        broken = check_gates(rep, QualityGates(require_settled=True), garment=g.name, shifts=shifts)
        rounds = sw["untangling"]
        rec.update({
            "status": "sewn",
            "vertices": rep["vertices"],
            "inside": rep["penetration"]["count"],
            "inside_deepest_mm": round(rep["penetration"]["max_depth_m"] * 1000, 2),
            "body_crossings": rep["body_intersections"],
            "self_intersections": rep["self_intersections"],
            "on_floor": rep["on_floor"],
            "seam_gap_mm": round(rep["seam_gap_max_m"] * 1000, 3),
            "gap_before_snap_mm": round(sw["gap_before_snap_m"] * 1000, 3),
            "settled": bool(sw["settling"]["settled"]),
            "sewing_seconds": sw["seconds"],
            "mesh_seconds": rep["mesh_seconds"],
            "closing_steps": sw["closing"]["steps"],
            "settling_steps": sw["settling"]["steps"],
            "at_rest": sw["settling"].get("at_rest"),
            "rest_steps": sw["settling"].get("rest_steps", 0),
            "untangle_rounds": len(rounds),
            "untangle_pairs_before": rounds[0]["pairs_before"] if rounds else 0,
            "untangle_pairs_after": rounds[-1]["pairs_after"] if rounds else 0,
            "untangle_seconds": round(sw["untangle_seconds"], 2),
            "untangle_share": sw["untangle_share"],
            "attempts": len(rep["attempts"]),
            "attempt": rep["attempt"],
            "strain_warp_mean": round(rep["strain"]["warp_mean"], 3),
            "strain_weft_mean": round(rep["strain"]["weft_mean"], 3),
            "finite": bool(np.isfinite(g.vertices).all()),
            "notes": list(sw["notes"]),
            "import_notes": len(imported.notes),
            "extent_m": [round(float(x), 3) for x in np.ptp(g.vertices, axis=0)],
            "lowest_m": round(float(g.vertices[:, 1].min()), 3),
            "opening_shift_cm": round(worst["shift_m"] * 100, 1) if worst else 0.0,
            "opening_shift_at": worst["landmark"] if worst else "",
            "gates_failed": [GATE_NAMES.get(f.gate, f.gate) for f in broken],
        })
        if drift_steps:
            rec.update(drift_check(g, body, sew_config(sew), drift_steps))
        if render is not None:
            from bolt.render import BODY_COLOR, GARMENT_COLOR, save_png
            from bolt.render import render as draw

            image = draw([(body.vertices, body.faces, BODY_COLOR), (g.vertices, g.triangles, GARMENT_COLOR)],
                         view="front", height=TILE_HEIGHT)
            save_png(render, image)
    except BoltInputError as err:
        from bolt.patterns.wearable import UnwearableError

        # the reader refused the design, or the body cannot wear it: not a sewing failure
        if rec["stage"] == "import" or isinstance(err, UnwearableError):
            rec.update({"status": "refused", "error": type(err).__name__, "message": str(err)})
        else:  # a typed error from meshing, placement or sewing: Bolt failed on a valid pattern
            rec.update({"status": "error", "error": type(err).__name__, "message": str(err)[:500],
                        "traceback": traceback.format_exc()[-2000:]})
    except Exception as err:  # noqa: BLE001  (a benchmark reports every failure)
        rec.update({"status": "error", "error": type(err).__name__, "message": str(err)[:500],
                    "traceback": traceback.format_exc()[-2000:]})
    rec["worker_seconds"] = round(time.perf_counter() - t_start, 2)
    rec["max_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    tmp = result.with_suffix(".tmp")
    tmp.write_text(json.dumps(rec))
    os.replace(tmp, result)


# -- the driver -----------------------------------------------------------------------------------


def designs(selection: str) -> list[dict]:
    """The corpus index rows whose name or type summary contains one of the comma-separated
    ``selection`` substrings (all rows when empty)."""
    with (CORPUS / "index.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    wanted = [s.strip().lower() for s in selection.split(",") if s.strip()]
    out = []
    for r in rows:
        name = r["file"].split("/")[0]
        if not wanted or any(w in name.lower() or w in r["type_summary"].lower() for w in wanted):
            out.append({"design": name, "spec": CORPUS / r["file"], "type": r["type_summary"].split(";")[0],
                        "summary": r["type_summary"]})
    return out


def gate_failures(rec: dict) -> list[str]:
    """The gates a sewn design breaks (empty: it passes): bolt.metrics.gates' own judgement, the
    one `bolt sew` and `bolt fit` apply, plus the placement of the openings and finiteness."""
    if rec["status"] != "sewn":
        return [rec["status"]]
    return (["non-finite"] if not rec["finite"] else []) + list(rec["gates_failed"])


COLUMNS = ("design", "type", "panels", "V", "sec", "inside(deep mm)", "body-x", "self-x", "floor", "gap mm",
           "settled",
           "slid cm", "untangle", "drift p99 mm", "result")


def row(rec: dict) -> tuple:
    if rec["status"] == "sewn":
        share = f"{rec['untangle_share'] * 100:.0f}%" if rec["untangle_rounds"] else "-"
        return (rec["design"], rec["type"], rec["panels"], rec["vertices"], f"{rec['seconds']:.1f}",
                f"{rec['inside']} ({rec['inside_deepest_mm']:.1f})", rec["body_crossings"],
                rec["self_intersections"], rec["on_floor"], f"{rec['seam_gap_mm']:.2f}",
                "yes" if rec["settled"] else "no",
                f"{rec['opening_shift_cm']:.1f} {rec['opening_shift_at']}", share,
                f"{rec['drift_p99_mm']:.1f}" if "drift_p99_mm" in rec else "-",
                "PASS" if rec["pass"] else "FAIL " + ",".join(rec["failures"]))
    detail = ": ".join(x for x in (rec.get("error") if rec["status"] == "error" else "", rec.get("message")) if x)
    sec = f">{rec['limit_s']:.0f}" if rec["status"] == "timeout" else "-"
    return (rec["design"], rec["type"], rec.get("panels", "-"), "-", sec, "-", "-", "-", "-", "-", "-", "-", "-", "-",
            f"{rec['status'].upper()} {detail[:160]}".strip())


def run_body(body_name: str, chosen: list[dict], args, out: Path | None, scratch: Path) -> list[dict]:
    from bolt.bodies import make_preset

    t0 = time.perf_counter()
    body = make_preset(body_name)
    build_s = time.perf_counter() - t0
    body_pickle = scratch / f"{body_name}.pickle"
    with open(body_pickle, "wb") as fh:
        pickle.dump(body, fh)
    print(f"\n== {body_name}: body built in {build_s:.1f} s; {len(chosen)} designs, edge {args.edge * 100:.1f} cm, "
          f"limit {args.timeout:.0f} s, {args.jobs} job(s)", flush=True)
    print(" | ".join(COLUMNS), flush=True)
    renders = out / "renders" / body_name if out else None
    if renders:
        renders.mkdir(parents=True, exist_ok=True)
    pending = list(chosen)
    running: dict = {}  # design -> (Popen, started, result path, row)
    records = []
    while pending or running:
        while pending and len(running) < args.jobs:
            d = pending.pop(0)
            result = scratch / f"{body_name}-{d['design']}.json"
            cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(d["spec"]), "--body-pickle",
                   str(body_pickle), "--edge", str(args.edge), "--result", str(result), "--sew", args.sew,
                   "--drift-steps", str(args.drift_steps)] + ([] if args.retry else ["--no-retry"])
            if renders:
                cmd += ["--render", str(renders / f"{d['design']}.png")]
            log = open(scratch / f"{body_name}-{d['design']}.log", "wb")  # noqa: SIM115
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
            running[d["design"]] = (proc, time.perf_counter(), result, d, log)
        time.sleep(0.2)
        for name, (proc, started, result, d, log) in list(running.items()):
            elapsed = time.perf_counter() - started
            code = proc.poll()
            if code is None and elapsed <= args.timeout:
                continue
            if code is None:
                os.killpg(proc.pid, signal.SIGKILL)  # the design's own process group
                proc.wait()
            log.close()
            del running[name]
            rec = {"body": body_name, "design": name, "type": d["type"], "summary": d["summary"],
                   "edge_m": args.edge, "limit_s": args.timeout, "wall_s": round(elapsed, 2)}
            if code is None:
                rec.update({"status": "timeout", "message": f"killed after {args.timeout:.0f} s"})
            elif result.exists():
                rec.update(json.loads(result.read_text()))
            else:
                tail = (scratch / f"{body_name}-{name}.log").read_text(errors="replace").strip().splitlines()[-3:]
                rec.update({"status": "crashed", "error": f"exit {code}", "message": " / ".join(tail)[-400:]})
            rec["failures"] = gate_failures(rec)
            rec["pass"] = not rec["failures"]
            records.append(rec)
            print(" | ".join(str(v) for v in row(rec)), flush=True)
    order = {d["design"]: i for i, d in enumerate(chosen)}
    records.sort(key=lambda r: order[r["design"]])
    return records


def summary(records: list[dict]) -> dict:
    sewn = [r for r in records if r["status"] == "sewn"]
    times = [r["seconds"] for r in sewn]
    limit = records[0]["limit_s"] if records else 0
    counts: dict = {}
    for r in records:
        for f in r["failures"]:
            counts[f] = counts.get(f, 0) + 1
    return {
        "designs": len(records),
        "passed": sum(r["pass"] for r in records),
        "sewn": len(sewn),
        "refused": sum(r["status"] == "refused" for r in records),
        "timeout": sum(r["status"] == "timeout" for r in records),
        "error": sum(r["status"] in ("error", "crashed") for r in records),
        "median_s": round(statistics.median(times), 1) if times else None,
        "max_s": round(max(times), 1) if times else None,
        "over_120_s": sum(t > 120 for t in times) + sum(r["status"] == "timeout" and limit > 120 for r in records),
        "failure_counts": dict(sorted(counts.items(), key=lambda kv: -kv[1])),
        # the drift check (reported, not a gate): designs whose vertices still move, p99 > 5 mm
        "drift_over_5mm": sum(r.get("drift_p99_mm", 0.0) > 5.0 for r in sewn),
        "drift_over_1mm": sum(r.get("drift_p99_mm", 0.0) > 1.0 for r in sewn),
        "at_rest": sum(bool(r.get("at_rest")) for r in sewn),
        "passed_drift_over_5mm": sum(r["pass"] and r.get("drift_p99_mm", 0.0) > 5.0 for r in sewn),
        # sewn again by bolt.patterns.sew.SEW_RETRY, and of those kept from the retry
        "retried": sum(r.get("attempts", 1) > 1 for r in sewn),
        "kept_retry": sum(r.get("attempt", "as configured") != "as configured" for r in sewn),
    }


def contact_sheet(records: list[dict], renders: Path, path: Path, columns: int = 8) -> None:
    """One tile per design: its front render, a caption, a red frame when it fails."""
    import numpy as np
    from PIL import Image, ImageDraw

    from bolt.render import save_png

    tile_w, tile_h, cap = 200, TILE_HEIGHT, 30
    columns = max(1, min(columns, len(records)))
    rows = (len(records) + columns - 1) // columns
    sheet = Image.new("RGB", (columns * tile_w, rows * (tile_h + cap)), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for k, rec in enumerate(records):
        x, y = (k % columns) * tile_w, (k // columns) * (tile_h + cap)
        png = renders / f"{rec['design']}.png"
        if png.exists():
            im = Image.open(png).convert("RGB")
            im.thumbnail((tile_w - 8, tile_h - 8))
            sheet.paste(im, (x + (tile_w - im.width) // 2, y + (tile_h - im.height) // 2))
        else:
            draw.rectangle([x + 6, y + 6, x + tile_w - 7, y + tile_h - 7], fill=(215, 215, 215))
            draw.text((x + 14, y + tile_h // 2), rec["status"].upper(), fill=(90, 90, 90))
        if not rec["pass"]:
            draw.rectangle([x + 1, y + 1, x + tile_w - 2, y + tile_h + cap - 2], outline=(220, 0, 0), width=4)
        status = "pass" if rec["pass"] else ",".join(rec["failures"])
        draw.text((x + 8, y + tile_h), f"{rec['design'].removeprefix('rand_s')} {rec['type'].split('/')[-1]}",
                  fill=(0, 0, 0))
        draw.text((x + 8, y + tile_h + 13), status[:32], fill=(0, 120, 0) if rec["pass"] else (200, 0, 0))
    save_png(path, np.asarray(sheet))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bodies", default=DEFAULT_BODIES, help="comma-separated body presets")
    ap.add_argument("--designs", default="", help="comma-separated substrings of design names or type summaries")
    ap.add_argument("--edge", type=float, default=0.015, help="target edge length [m]")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per design")
    ap.add_argument("--jobs", type=int, default=1, help="designs sewn at once")
    ap.add_argument("--out", type=Path, help="folder for results.json/csv, renders and contact sheets")
    ap.add_argument("--sew", default="", help="SewConfig overrides, key=value,... (e.g. closing_gravity=1.0)")
    ap.add_argument("--no-retry", dest="retry", action="store_false",
                    help="do not sew a garment left tangled again (bolt.patterns.sew.SEW_RETRY), "
                         "to compare --sew settings alone")
    ap.add_argument("--drift-steps", type=int, default=30,
                    help="steps of the drift check after sewing (0: none); reported, not a gate")
    # the worker's own arguments (internal)
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--body-pickle", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--result", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--render", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        work(args.worker, args.body_pickle, args.edge, args.result, args.render, args.sew, args.drift_steps,
             args.retry)
        return
    if args.jobs < 1 or args.timeout <= 0:
        ap.error("--jobs must be >= 1 and --timeout > 0")
    chosen = designs(args.designs)
    if not chosen:
        ap.error(f"no corpus design matches {args.designs!r}")
    from bolt.bodies import preset

    bodies = [b.strip() for b in args.bodies.split(",") if b.strip()]
    for b in bodies:
        preset(b)  # an unknown name fails before any body is built
    out = args.out
    if out:
        out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    all_records, summaries = [], {}
    with tempfile.TemporaryDirectory(prefix="bolt-corpus-") as tmp:
        for body_name in bodies:
            records = run_body(body_name, chosen, args, out, Path(tmp))
            all_records += records
            summaries[body_name] = summary(records)
            if out:
                contact_sheet(records, out / "renders" / body_name, out / f"sheet_{body_name}.png")
                _write_results(out, all_records, summaries, args)
    print(f"\nsummary (edge {args.edge * 100:.1f} cm, limit {args.timeout:.0f} s; gates: 0 inside, 0 body crossings, "
          "0 self-intersections, nothing on the floor, seam gap <= 1 mm, settled, top opening within 3 cm of the "
          "design's placement)")
    for body_name, s in summaries.items():
        print(f"{body_name}: {s['passed']} of {s['designs']} pass; sewn {s['sewn']}, refused {s['refused']}, "
              f"timed out {s['timeout']}, errors {s['error']}; median {s['median_s']} s, max {s['max_s']} s "
              f"(sewn designs), over 120 s: {s['over_120_s']}; failures {s['failure_counts']}; still moving "
              f"(drift p99 > 5 mm): {s['drift_over_5mm']}, of them passing: {s['passed_drift_over_5mm']}; drift p99 "
              f"> 1 mm: {s['drift_over_1mm']}; at rest: {s['at_rest']}; sewn again "
              f"(SEW_RETRY): {s['retried']}, kept from the retry: {s['kept_retry']}")
    print(f"total {time.perf_counter() - t0:.0f} s")


def _write_results(out: Path, records: list[dict], summaries: dict, args) -> None:
    from dataclasses import asdict

    from bolt.metrics.gates import QualityGates

    data = {"edge_m": args.edge, "timeout_s": args.timeout, "jobs": args.jobs, "sew": args.sew,
            "gates": asdict(QualityGates(require_settled=True)),
            "cpu_count": os.cpu_count(), "summary": summaries, "designs": records}
    (out / "results.json").write_text(json.dumps(data, indent=1))
    keys = ["body", "design", "type", "status", "pass", "failures", "panels", "vertices", "seconds", "inside",
            "inside_deepest_mm", "body_crossings", "self_intersections", "on_floor", "seam_gap_mm",
            "gap_before_snap_mm", "settled", "opening_shift_cm", "opening_shift_at", "untangle_share",
            "untangle_pairs_before", "untangle_pairs_after", "closing_steps", "settling_steps", "max_rss_mb", "wall_s",
            "message"]
    with (out / "results.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in records:
            w.writerow({**r, "failures": ";".join(r["failures"])})


if __name__ == "__main__":
    main()
