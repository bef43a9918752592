"""`bolt batch` with the real job: a character fitted end to end per (body, outfit) pair."""

import json

import yaml
from click.testing import CliRunner
from tests.conftest import torso_tube

from bolt.batch.cli import command
from bolt.io import write_garment
from bolt.pipeline.outfit import OutfitEntry, OutfitSpec, write_outfit


def test_fit_jobs_make_characters_and_resume(tmp_path, female_body):
    write_garment(tmp_path / "band.bolt.json", torso_tube(female_body, nu=30, nv=6, name="band"))
    write_outfit(tmp_path / "outfit.yaml", OutfitSpec(name="band", garments=(OutfitEntry("band.bolt.json", layer=0),)))
    manifest = tmp_path / "batch.yaml"
    manifest.write_text(yaml.safe_dump({
        "job": "fit",
        "bodies": [{"preset": "obese-1"}],
        "outfits": [{"file": "outfit.yaml", "source": "female-average"}],
        "output": "out",
        "workers": 1,
        "settings": {"cell_size": 0.05, "max_steps": 20, "render_height": 64},
    }))
    runner = CliRunner()
    res = runner.invoke(command, [str(manifest), "--no-progress"])
    assert res.exit_code == 0, res.output
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    (job,) = report["jobs"]
    assert job["state"] == "done", job
    folder = tmp_path / "out" / "jobs" / job["job_id"]
    assert (folder / "character.glb").is_file()
    assert json.loads((folder / "report.json").read_text())["status"] == "ok"
    assert job["result"]["metrics"]["band.inside"] == 0
    res = runner.invoke(command, [str(manifest), "--no-progress"])
    assert res.exit_code == 0 and "1 already finished" in res.output
