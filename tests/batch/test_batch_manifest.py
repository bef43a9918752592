"""Manifests: what they expand to, and every validator fed the bad input it exists for."""

import pytest

from bolt.batch import JOB_KINDS, ManifestError, job_kind, load_manifest, parse_manifest, register_job
from bolt.model import BoltInputError


@pytest.fixture
def outfit_kind():
    """A registered kind that needs outfits (stands in for ``fit`` until it lands)."""
    register_job("outfit-test", "tests.batch.batch_faults:fault_job", needs_outfit=True, settings={"quality": "draft"},
                 choices={"quality": ("draft", "final")})
    yield "outfit-test"
    del JOB_KINDS["outfit-test"]


def write(tmp_path, text, name="m.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_bodies_expand_presets_phenotypes_grids_and_files(tmp_path):
    (tmp_path / "scans").mkdir()
    (tmp_path / "scans" / "alice.glb").write_bytes(b"glTF")
    m = load_manifest(write(tmp_path, """
output: results
bodies:
  - female-average
  - presets: [obese-1, obese-2]
  - {preset: child, name: child-heavy, phenotype: {weight: 0.9}}
  - {name: tall-thin, phenotype: {height: 0.6, weight: 0.1}, local_changes: {stomach-pregnant-incr: 0.5}}
  - {file: scans/alice.glb}
  - {name: grid, grid: {gender: [0, 1], weight: [0.2, 0.6, 1.0]}, phenotype: {height: 0.4}}
settings: {png: false}
"""))
    names = [b["name"] for b in m.bodies]
    assert names[:6] == ["female-average", "obese-1", "obese-2", "child-heavy", "tall-thin", "alice"]
    assert names[6:] == [f"grid-gender{g}-weight{w}" for g in (0, 1) for w in ("0.2", "0.6", "1")]
    assert m.bodies[3] == {"name": "child-heavy", "preset": "child", "phenotype": {"weight": 0.9}}
    assert m.bodies[5]["file"] == str((tmp_path / "scans" / "alice.glb").resolve())
    assert m.bodies[7]["phenotype"] == {"height": 0.4, "gender": 0.0, "weight": 0.6}
    assert m.output == (tmp_path / "results").resolve()
    assert m.settings == {"influences": 4, "png": False, "png_height": 256}  # kind defaults filled in
    jobs = m.jobs()
    assert [j.job_id for j in jobs] == names and all(j.spec["outfit"] is None for j in jobs)
    assert (m.retries, m.max_crashes, m.timeout, m.workers) == (2, 2, 1800.0, None)


def test_outfits_cross_product_and_explicit_list(tmp_path, outfit_kind):
    for f in ("casual.yaml", "tee.bolt.json", "jeans.bolt.json"):
        (tmp_path / f).write_text("{}")
    head = f"job: {outfit_kind}\nbodies: [female-average, obese-1]\n"
    head += "outfits: [casual.yaml, {name: tee-jeans, garments: [tee.bolt.json, jeans.bolt.json],"
    head += " source: male-average}]\n"
    m = parse_manifest(__import__("yaml").safe_load(head), path=tmp_path / "m.yaml")
    assert [j.job_id for j in m.jobs()] == ["female-average__casual", "female-average__tee-jeans",
                                            "obese-1__casual", "obese-1__tee-jeans"]
    assert m.jobs()[1].spec["outfit"]["garments"][1] == str((tmp_path / "jeans.bolt.json").resolve())
    assert m.jobs()[1].spec["outfit"]["source"] == {"preset": "male-average"} and "source" not in m.outfits[0]
    m = load_manifest(write(tmp_path, head + "characters: [{body: obese-1, outfit: casual}]\n"))
    assert [(j.body, j.outfit) for j in m.jobs()] == [("obese-1", "casual")]


def test_job_kinds_by_name_or_import_path():
    assert job_kind("body").target == "bolt.batch.jobs:body_job"
    assert job_kind("tests.batch.batch_faults:fault_job").settings is None
    assert job_kind("fit").target == "bolt.pipeline.batch_job:fit_job" and job_kind("fit").needs_outfit
    with pytest.raises(BoltInputError, match="unknown job kind 'knit'"):
        job_kind("knit")
    with pytest.raises(BoltInputError, match="not an import path"):
        register_job("x", "no-colon")


BAD = [
    ("bodies: [female-average]\nbodys: []\n", "bodys", "unknown key 'bodys'"),
    ("version: 2\nbodies: [female-average]\n", "version", "unsupported version"),
    ("job: knit\nbodies: [female-average]\n", "job", "unknown job kind 'knit'"),
    ("job: fit\nbodies: [female-average]\n", "outfits", "the 'fit' job needs outfits"),
    ("job: [body]\nbodies: [female-average]\n", "job", "must be a name"),
    ("output: 3\nbodies: [female-average]\n", "output", "must be a path"),
    ("output: out\n", "bodies", "no bodies"),
    ("bodies: []\n", "bodies", "no bodies"),
    ("bodies: [nobody]\n", "bodies[0].preset", "unknown body preset 'nobody'"),
    ("bodies: [{presets: [child, nobody]}]\n", "bodies[0].presets", "unknown body preset 'nobody'"),
    ("bodies: [{presets: child}]\n", "bodies[0].presets", "must be a list"),
    ("bodies: [{presets: [child], name: x}]\n", "bodies[0].name", "named after their presets"),
    ("bodies: [{preset: child, skin: dark}]\n", "bodies[0].skin", "unknown key 'skin'"),
    ("bodies: [{preset: child, file: a.glb}]\n", "bodies[0]", "not preset and file"),
    ("bodies: [{name: x, phenotype: {weight: 1.5}}]\n", "bodies[0].phenotype.weight", "in [0.0, 1.0]"),
    ("bodies: [{name: x, phenotype: {weight: heavy}}]\n", "bodies[0].phenotype.weight", "in [0.0, 1.0]"),
    ("bodies: [{name: x, phenotype: {wieght: 0.5}}]\n", "bodies[0].phenotype.wieght", "unknown phenotype"),
    ("bodies: [{name: x, local_changes: {a: -2}}]\n", "bodies[0].local_changes.a", "in [-1.0, 1.0]"),
    ("bodies: [{phenotype: {weight: 0.5}}]\n", "bodies[0].name", "needs a name"),
    ("bodies: [{name: ../up, phenotype: {}}]\n", "bodies[0].name", "not a usable name"),
    ("bodies: [{name: a__b, phenotype: {}}]\n", "bodies[0].name", "not a usable name"),
    ("bodies: [{name: x}]\n", "bodies[0]", "says no body"),
    ("bodies: [3]\n", "bodies[0]", "must be a mapping"),
    ("bodies: [{file: missing.glb}]\n", "bodies[0].file", "no such body file"),
    ("bodies: [{file: m.yaml}]\n", "bodies[0].file", "must be .glb or .obj"),
    ("bodies: [{grid: {weight: [0, 1]}}]\n", "bodies[0].name", "needs a name"),
    ("bodies: [{name: g, grid: {weight: []}}]\n", "bodies[0].grid.weight", "non-empty list"),
    ("bodies: [{name: g, grid: {weight: [0, 2]}}]\n", "bodies[0].grid.weight", "in [0.0, 1.0]"),
    ("bodies: [{name: g, grid: [0, 1]}]\n", "bodies[0].grid", "map phenotype parameters"),
    ("bodies: [child, {preset: female-average, name: child}]\n", "bodies", "two entries are named 'child'"),
    ("bodies: [child]\noutfits: [a.yaml]\n", "outfits", "takes no outfits"),
    ("bodies: [child]\ncharacters: pairs\n", "characters", "must be 'cross' or a list"),
    ("bodies: [child]\ncharacters: [{body: adult}]\n", "characters[0].body", "no body named 'adult'"),
    ("bodies: [child]\ncharacters: [{body: child, outfit: x}]\n", "characters[0].outfit", "no outfit named 'x'"),
    ("bodies: [child]\ncharacters: [{body: child}, {body: child}]\n", "characters[1]", "listed twice"),
    ("bodies: [child]\nsettings: {png: 1}\n", "settings.png", "must be a bool"),
    ("bodies: [child]\nsettings: {influences: 6}\n", "settings.influences", "one of [4, 8]"),
    ("bodies: [child]\nsettings: {colour: red}\n", "settings.colour", "has no setting 'colour'"),
    ("bodies: [child]\nsettings: [png]\n", "settings", "must be a mapping"),
    ("bodies: [child]\nretries: -1\n", "retries", "whole number >= 0"),
    ("bodies: [child]\nretries: two\n", "retries", "whole number >= 0"),
    ("bodies: [child]\nmax_crashes: 0\n", "max_crashes", "whole number >= 1"),
    ("bodies: [child]\nworkers: 0\n", "workers", "whole number >= 1"),
    ("bodies: [child]\ntimeout: 0\n", "timeout", "positive number of seconds"),
    ("bodies: [child]\ntimeout: soon\n", "timeout", "positive number of seconds"),
    ("- child\n", None, "must be a mapping of keys"),
    ("bodies: [child\n", "line 2", "not valid YAML"),
]


@pytest.mark.parametrize("text, element, message", BAD, ids=[b[2] + f" [{i}]" for i, b in enumerate(BAD)])
def test_bad_manifest_is_refused_naming_file_key_and_fix(tmp_path, text, element, message):
    path = write(tmp_path, text)
    with pytest.raises(ManifestError) as info:
        load_manifest(path)
    err = info.value
    assert message in err.problem
    assert err.file == str(path) and err.element == element and err.fix


def test_outfit_validators(tmp_path, outfit_kind):
    (tmp_path / "a.yaml").write_text("{}")
    cases = [
        ("bodies: [child]\n", "outfits", "needs outfits"),
        ("bodies: [child]\noutfits: {a: 1}\n", "outfits", "must be a list"),
        ("bodies: [child]\noutfits: [{file: a.yaml, garments: [a.yaml]}]\n", "outfits[0]", "either file or garments"),
        ("bodies: [child]\noutfits: [{garments: [a.yaml]}]\n", "outfits[0].name", "needs a name"),
        ("bodies: [child]\noutfits: [{name: x, garments: []}]\n", "outfits[0].garments", "list of paths"),
        ("bodies: [child]\noutfits: [missing.yaml]\n", "outfits[0].file", "no such outfit file"),
        ("bodies: [child]\noutfits: [{file: a.yaml, size: L}]\n", "outfits[0].size", "unknown key 'size'"),
        ("bodies: [child]\noutfits: [a.yaml, {file: a.yaml}]\n", "outfits", "two entries are named 'a'"),
        ("bodies: [child]\noutfits: [a.yaml]\ncharacters: [{body: child}]\n", "characters[0].outfit", "no outfit"),
        ("bodies: [child]\noutfits: [a.yaml]\nsettings: {quality: best}\n", "settings.quality", "one of"),
        ("bodies: [child]\noutfits: [{file: a.yaml, source: nobody}]\n", "outfits[0].source", "neither a body preset"),
        ("bodies: [child]\noutfits: [{file: a.yaml, source: s.glb}]\n", "outfits[0].source", "no such source body"),
    ]
    for text, element, message in cases:
        path = write(tmp_path, f"job: {outfit_kind}\n" + text)
        with pytest.raises(ManifestError) as info:
            load_manifest(path)
        assert message in info.value.problem and info.value.element == element and info.value.fix, text


def test_missing_manifest_and_binary_manifest(tmp_path):
    with pytest.raises(ManifestError, match="no such manifest file"):
        load_manifest(tmp_path / "none.yaml")
    (tmp_path / "bin.yaml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ManifestError, match="not a text file"):
        load_manifest(tmp_path / "bin.yaml")
