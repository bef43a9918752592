"""``bolt demo --quick``: the shipped outfit on one target, and a gallery whose links resolve."""

from __future__ import annotations

import json
import re

from click.testing import CliRunner

from bolt.pipeline.cli import demo_command


def test_quick_demo_writes_a_gallery_whose_links_all_resolve(tmp_path):
    out = tmp_path / "demo"
    res = CliRunner().invoke(demo_command, ["--out", str(out), "--quick"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "index.html" in res.output and "1 of 1 characters fitted and passed the quality gates" in res.output
    page = (out / "index.html").read_text()
    links = set(re.findall(r"(?:src|href)='([^']+)'", page))
    assert any(link.endswith(".glb") for link in links) and any(link.endswith(".svg") for link in links)
    assert sum(link.endswith(".png") for link in links) == 6  # source + the target, 3 views each
    for link in links:
        assert (out / link).is_file(), link
    report = json.loads((out / "female-slim" / "report.json").read_text())
    assert report["status"] == "ok" and set(report["garments"]) == {"trousers", "t-shirt", "hi-vis-vest"}
    assert report["quality"]["passed"] and "1 of 1 characters passed the quality gates" in page
    assert "quality gates passed" in page
    # the table shows every garment
    for g in ("trousers", "t-shirt", "hi-vis-vest"):
        assert f"<td>{g}</td>" in page


def test_unknown_demo_target_fails_before_any_work(tmp_path):
    res = CliRunner().invoke(demo_command, ["--out", str(tmp_path / "d"), "--targets", "giant"])
    assert res.exit_code == 3 and "giant" in res.output
    assert not (tmp_path / "d" / "index.html").exists()


def test_the_shipped_outfit_is_meshed_at_the_default_quality():
    """The demo outfit ships at ``standard`` (1.5 cm): its garments' median pattern edge is within
    10 % of the preset's, so that a default fit names none of them coarser."""
    from bolt.pipeline.demo import DEMO_OUTFIT, SHIPPED_QUALITY
    from bolt.pipeline.outfit import load_outfit_items
    from bolt.quality import DEFAULT_QUALITY, QUALITIES, median_edge_length

    assert SHIPPED_QUALITY == DEFAULT_QUALITY
    edge = QUALITIES[SHIPPED_QUALITY].edge_length
    for item in load_outfit_items(DEMO_OUTFIT):
        assert abs(median_edge_length(item.garment) / edge - 1.0) < 0.10, item.garment.name


def test_another_quality_sews_the_outfit_at_its_edges_first(tmp_path, monkeypatch):
    """``--quality draft`` sews the outfit at draft's 2.5 cm into OUT/source-draft/ and fits that
    one with draft's transfer cells (the sewing and the fit are stood in for: they are tested
    elsewhere); the shipped quality sews nothing."""
    import bolt.pipeline.demo as demo
    import bolt.pipeline.make_demo_outfit as make
    from bolt.quality import QUALITIES

    sewn, fitted = [], []

    def sew_stand_in(edge_length, out, echo=print):
        sewn.append((edge_length, out))
        return demo.DEMO_OUTFIT

    def fit_stand_in(target, items, out, config, **kwargs):
        fitted.append(config)
        raise demo.FitError("transfer", RuntimeError("stand-in"), _failure(out))

    monkeypatch.setattr(make, "make_demo_outfit", sew_stand_in)
    monkeypatch.setattr(demo, "fit_character", fit_stand_in)
    monkeypatch.setattr(demo, "_render_source", lambda *a, **k: {})
    monkeypatch.setattr("bolt.pipeline.gallery.write_gallery", lambda out, *a, **k: out / "index.html")
    demo.run_demo(tmp_path / "d", targets=["child"], quality="draft", echo=lambda *a: None)
    assert sewn == [(QUALITIES["draft"].edge_length, tmp_path / "d" / "source-draft")]
    assert fitted[0].quality == "draft" and fitted[0].transfer.cell_size == QUALITIES["draft"].cell_size
    demo.run_demo(tmp_path / "e", targets=["child"], echo=lambda *a: None)
    assert len(sewn) == 1 and fitted[1].quality == "standard"


def _failure(out):
    out.parent.mkdir(parents=True, exist_ok=True)
    path = out.parent / f"{out.name}.failed" / "report.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps({"status": "failed"}))
    return path


def test_quick_and_quality_together_are_a_usage_error(tmp_path):
    res = CliRunner().invoke(demo_command, ["--out", str(tmp_path / "d"), "--quick", "--quality", "high"])
    assert res.exit_code == 2 and "--quality" in res.output
    res = CliRunner().invoke(demo_command, ["--out", str(tmp_path / "d"), "--quality", "ultra"])
    assert res.exit_code == 2 and "ultra" in res.output
