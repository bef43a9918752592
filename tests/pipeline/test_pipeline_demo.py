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
