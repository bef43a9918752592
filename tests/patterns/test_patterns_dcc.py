"""DCC import: UV islands become panels, 3D-coincident outline vertices become seams; broken
exports (overlapping islands, no seams, no UVs, ...) are refused with typed errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from bolt.model import (
    BoltInputError,
    FileFormatError,
    NonFiniteError,
    PatternError,
    SeamError,
    UnitsError,
)
from bolt.patterns import build_pattern, mesh_pattern
from bolt.patterns.dcc import dcc_layout, read_dcc_garment, write_dcc_obj, write_dcc_usd
from conftest import grid_panel, tube_garment

# -- hand-made OBJ files ------------------------------------------------------------------------


def squares_obj(path, *, uv_offset=(0.3, 0.0), b_shift=(0.2, 0.0, 0.0), b_uv_scale=1.0, groups=("front", "back"),
                materials=("cloth", "cloth"), per_corner_vt=True, n=3, size=0.2):
    """Two square panels side by side in 3D (the second moved by ``b_shift``: (0.2, 0, 0) makes them
    share the edge x = 0.2, welded), each its own UV island (the second moved by ``uv_offset``).
    ``per_corner_vt`` writes one vt per face corner (unshared), as some exporters do."""
    uv, tris, idx = grid_panel(size, size, n, n)
    a3 = np.concatenate([uv, np.zeros((len(uv), 1))], axis=1)
    b3 = a3 + np.array(b_shift)
    v = list(a3)
    b_ids = []
    for p in b3:  # weld the second panel's vertices onto the first's where they coincide
        d = np.linalg.norm(np.array(v) - p, axis=1)
        if d.min() < 1e-12:
            b_ids.append(int(d.argmin()))
        else:
            v.append(p)
            b_ids.append(len(v) - 1)
    panels = [(np.arange(len(uv)), uv), (np.array(b_ids), uv * np.array([b_uv_scale, 1.0]) + np.array(uv_offset))]
    lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in v]
    vt_lines, face_lines, count = [], [], 0
    for (ids, puv), g, m in zip(panels, groups, materials):
        face_lines += [f"g {g}", f"usemtl {m}"]
        if not per_corner_vt:
            base = count
            vt_lines += [f"vt {float(a)!r} {float(b)!r}" for a, b in puv]
            count += len(puv)
        for t in tris:
            corners = []
            for c in t:
                if per_corner_vt:
                    vt_lines.append(f"vt {float(puv[c][0])!r} {float(puv[c][1])!r}")
                    count += 1
                    corners.append(f"{ids[c] + 1}/{count}")
                else:
                    corners.append(f"{ids[c] + 1}/{base + c + 1}")
            face_lines.append("f " + " ".join(corners))
    path.write_text("\n".join(lines + vt_lines + face_lines) + "\n")
    return path


def test_two_welded_squares_become_two_panels_and_one_seam(tmp_path):
    path = squares_obj(tmp_path / "squares.obj", groups=("sleeve_Left", "pocket-ish thing"))
    imported = read_dcc_garment(path, fabric="denim")
    g = imported.garment
    assert [p.name for p in g.panels] == ["sleeve_Left", "pocket-ish thing"]
    assert [p.label for p in g.panels] == ["sleeve", "pocket"]  # from a word of the name
    assert all(p.fabric.name == "denim" for p in g.panels)
    assert all(p.grain_angle == pytest.approx(np.pi / 2) for p in g.panels)  # +v, as Bolt's own panels
    assert any("word of the group name" in n for n in imported.notes)
    assert len(g.seams) == 1
    seam = g.seams[0]
    assert len(seam.side_a) == 3 and seam.gathering == 1.0
    # sewn vertices coincide in 3D, lie on x = 0.2, and are ordered along the edge
    assert np.allclose(g.vertices[seam.side_a], g.vertices[seam.side_b])
    assert np.allclose(g.vertices[seam.side_a][:, 0], 0.2)
    assert np.all(np.abs(np.diff(g.vertices[seam.side_a][:, 1])) > 0.09)
    assert g.vertex_count == 18  # 15 welded 3D vertices, the 3 seam ones split in two
    # side a on one panel, side b on the other
    assert len({int(g.vertex_panel[v]) for v in seam.side_a}) == 1
    assert g.vertex_panel[seam.side_a[0]] != g.vertex_panel[seam.side_b[0]]


def test_shared_vt_and_unknown_names_give_body_labels_and_a_note(tmp_path):
    path = squares_obj(tmp_path / "s.obj", groups=("piece", "piece"), per_corner_vt=False)
    imported = read_dcc_garment(path)
    assert [p.name for p in imported.garment.panels] == ["piece-1", "piece-2"]
    assert [p.label for p in imported.garment.panels] == ["body", "body"]
    assert any("label 'body'" in n for n in imported.notes)
    assert imported.garment.panels[0].fabric.name == "cotton-jersey"


def test_material_name_gives_the_label(tmp_path):
    path = squares_obj(tmp_path / "s.obj", groups=("A", "B"), materials=("collar", "hood"))
    assert [p.label for p in read_dcc_garment(path).garment.panels] == ["collar", "hood"]


def test_unequal_seam_sides_get_a_gathering_ratio(tmp_path):
    # the second panel's UVs 10 % wider is not a length change along the sewn edge (it runs along v):
    # stretch v instead by transposing the roles: sew along y = 0.2 (the top of the first square)
    path = squares_obj(tmp_path / "g.obj", b_shift=(0.0, 0.2, 0.0), b_uv_scale=1.1, uv_offset=(0.0, 0.3))
    imported = read_dcc_garment(path)
    (seam,) = imported.garment.seams
    g = imported.garment
    la = np.linalg.norm(np.diff(g.pattern[seam.side_a], axis=0), axis=1).sum()
    lb = np.linalg.norm(np.diff(g.pattern[seam.side_b], axis=0), axis=1).sum()
    assert seam.gathering == pytest.approx(la / lb)
    assert seam.gathering in (pytest.approx(1 / 1.1), pytest.approx(1.1))
    assert any("gathering" in n for n in imported.notes)


def test_units_are_detected_or_given(tmp_path):
    g = tube_garment()
    for units, scale in (("cm", 100.0), ("mm", 1000.0)):
        write_dcc_obj(tmp_path / f"tube-{units}.obj", g, layout=True, units=units, sidecar=False)
        imported = read_dcc_garment(tmp_path / f"tube-{units}.obj")
        assert imported.metres_per_unit == imported.pattern_metres_per_unit == pytest.approx(1 / scale)
        assert len(imported.garment.seams) == 2
        assert np.ptp(imported.garment.vertices[:, 1]) == pytest.approx(0.4)
    given = read_dcc_garment(tmp_path / "tube-cm.obj", units="cm")
    assert given.metres_per_unit == 0.01 and any("units given" in n for n in given.notes)
    with pytest.raises(UnitsError, match="unknown units"):
        read_dcc_garment(tmp_path / "tube-cm.obj", units="furlong")


def test_uvs_not_at_pattern_scale_are_refused(tmp_path):
    g = tube_garment()
    path = tmp_path / "atlas.obj"
    write_dcc_obj(path, g.with_pattern(g.pattern * 0.2), layout=True, sidecar=False)  # a 0..1-ish atlas
    with pytest.raises(UnitsError, match="not at pattern scale") as err:
        read_dcc_garment(path)
    assert str(path) in str(err.value) and "units=" in str(err.value)


# -- round trips of garments made by the project ----------------------------------------------


@pytest.fixture(scope="module")
def library_garments(female_body):
    out = {}
    for name in ("t-shirt", "hi-vis-vest"):
        out[name], _ = mesh_pattern(build_pattern(name, female_body), edge_length=0.03, body=female_body)
    return out


@pytest.mark.parametrize("suffix", [".obj", ".usda"])
@pytest.mark.parametrize("name", ["t-shirt", "hi-vis-vest"])
def test_library_garment_round_trips_through_dcc_form(library_garments, tmp_path, name, suffix):
    original = library_garments[name]
    path = tmp_path / f"{name}{suffix}"
    (write_dcc_obj if suffix == ".obj" else write_dcc_usd)(path, original, sidecar=False)  # as a DCC tool exports
    imported = read_dcc_garment(path)
    g = imported.garment  # constructed, so it validated (seam lengths, boundaries, areas)
    assert len(g.panels) == len(original.panels)
    assert sorted(p.label for p in g.panels) == sorted(p.label for p in original.panels)
    if suffix == ".obj":
        assert [p.name for p in g.panels] == [p.name for p in original.panels]
    # every vertex keeps its pattern coordinate (1e-6 m; USD stores float32) and its panel
    dist, match = cKDTree(original.pattern).query(g.pattern)
    assert dist.max() < 1e-6
    assert len(np.unique(match)) == original.vertex_count == g.vertex_count
    original_label = np.array([p.label for p in original.panels])[original.vertex_panel[match]]
    assert (original_label == np.array([p.label for p in g.panels])[g.vertex_panel]).all()
    # the same seam groups, and the same sewn pairs
    assert {frozenset(match[grp].tolist()) for grp in g.seam_groups} == \
        {frozenset(grp.tolist()) for grp in original.seam_groups}
    pairs = lambda gar, idx: {frozenset((int(idx[a]), int(idx[b]))) for a, b in gar.seam_pairs}
    assert pairs(g, match) == pairs(original, np.arange(original.vertex_count))
    # welded seams: every seam group sits at one 3D point
    assert np.abs(g.seam_offsets).max() < 1e-6


def test_tube_fixture_round_trips_with_its_panels_laid_apart(tmp_path):
    original = tube_garment()  # front and back share their pattern coordinates
    with pytest.raises(PatternError, match="overlap"):
        write_dcc_obj(tmp_path / "as-is.obj", original, sidecar=False)
        read_dcc_garment(tmp_path / "as-is.obj")
    write_dcc_obj(tmp_path / "tube.obj", original, layout=True, sidecar=False)
    g = read_dcc_garment(tmp_path / "tube.obj").garment
    laid = dcc_layout(original, layout=True)
    dist, match = cKDTree(laid).query(g.pattern)
    assert dist.max() < 1e-9 and len(np.unique(match)) == original.vertex_count
    assert np.allclose(g.vertices, original.vertices[match], atol=1e-12)  # the fixture's seams coincide
    pairs = lambda gar, idx: {frozenset((int(idx[a]), int(idx[b]))) for a, b in gar.seam_pairs}
    assert pairs(g, match) == pairs(original, np.arange(original.vertex_count))


def test_an_annulus_island_is_one_panel_with_a_hole(tmp_path):
    uv, tris, idx = grid_panel(0.3, 0.3, 4, 4)
    centre = [idx(1, 1), idx(2, 1), idx(2, 2), idx(1, 2)]
    keep = [t for t in tris if not (set(t) <= set(centre))]  # drop the middle square
    lines = [f"v {float(u)!r} {float(v)!r} 0.0" for u, v in uv]
    lines += [f"vt {float(u)!r} {float(v)!r}" for u, v in uv] + ["g yoke"]
    lines += ["f " + " ".join(f"{c + 1}/{c + 1}" for c in t) for t in keep]
    (tmp_path / "ring.obj").write_text("\n".join(lines) + "\n")
    g = read_dcc_garment(tmp_path / "ring.obj").garment
    assert len(g.panels) == 1 and g.panels[0].label == "yoke" and len(g.boundary_loops) == 2
    assert g.seams == ()


# -- broken exports -----------------------------------------------------------------------------


def _error(exc, path, *parts, **options):
    with pytest.raises(exc) as err:
        read_dcc_garment(path, **options)
    text = str(err.value)
    assert str(path) in text and "Fix:" in text
    for part in parts:
        assert part in text, text
    return err.value


def test_overlapping_islands_are_refused(tmp_path):
    crossing = squares_obj(tmp_path / "cross.obj", uv_offset=(0.05, 0.07))
    _error(PatternError, crossing, "overlap", "outlines cross", "'front' and 'back'")
    inside = tmp_path / "inside.obj"
    squares_obj(inside, uv_offset=(0.05, 0.05), b_uv_scale=1.0, n=3)
    text = inside.read_text().splitlines()  # shrink the second island to lie inside the first
    out, panel = [], 0
    vt_count = sum(1 for s in text if s.startswith("vt"))
    for s in text:
        if s.startswith("vt"):
            panel += 1
            u, v = map(float, s.split()[1:])
            if panel > vt_count // 2:
                u, v = 0.05 + 0.3 * (u - 0.05), 0.05 + 0.3 * (v - 0.05)
            s = f"vt {u!r} {v!r}"
        out.append(s)
    inside.write_text("\n".join(out) + "\n")
    _error(PatternError, inside, "overlap", "inside", units="m")


def test_islands_touching_in_uv_are_refused(tmp_path):
    # the squares share one corner in 3D, and that corner has the same UV in both islands
    path = squares_obj(tmp_path / "touch.obj", b_shift=(0.2, 0.2, 0.0), uv_offset=(0.2, 0.2))
    _error(PatternError, path, "touch at UV point")


def test_no_seams_between_islands_is_an_error_naming_the_gap(tmp_path):
    path = squares_obj(tmp_path / "apart.obj", b_shift=(0.203, 0.0, 0.0))
    err = _error(SeamError, path, "no seams found", "3 mm apart", "tolerance=")
    assert err.element == "seams"
    # a larger tolerance sews them
    assert len(read_dcc_garment(path, tolerance=0.004).garment.seams) == 1


def test_faces_without_uvs_are_refused(tmp_path):
    path = tmp_path / "plain.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    _error(PatternError, path, "no texture coordinates")


def test_a_closed_island_is_not_a_panel(tmp_path):
    path = tmp_path / "tet.obj"
    path.write_text("v 0 0 0\nv 0.2 0 0\nv 0 0.2 0\nv 0 0 0.2\n"
                    "vt 0 0\nvt 0.3 0\nvt 0 0.3\nvt 0.1 0.1\n"
                    "f 1/1 3/3 2/2\nf 1/1 2/2 4/4\nf 2/2 3/3 4/4\nf 3/3 1/1 4/4\n")
    _error(PatternError, path, "not a flat panel", "closed")


def test_a_folded_island_is_refused(tmp_path):
    path = tmp_path / "fold.obj"
    path.write_text("v 0 0 0\nv 0.2 0 0\nv 0.2 0.2 0\nv 0 0.2 0\n"
                    "vt 0 0\nvt 0.2 0\nvt 0.2 0.2\nvt 0.25 -0.05\n"
                    "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    _error(PatternError, path, "folds over itself")


@pytest.mark.parametrize("text, exc, part", [
    ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n",
     FileFormatError, "triangles only"),
    ("v 0 0 nan\nv 0.1 0 0\nv 0 0.1 0\nvt 0 0\nvt 0.1 0\nvt 0 0.1\nf 1/1 2/2 3/3\n", NonFiniteError, "not finite"),
    ("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nvt 0 0\nvt 0.1 0\nf 1/1 2/2 3/3\n", FileFormatError, "texture coordinate"),
])
def test_malformed_obj_is_refused(tmp_path, text, exc, part):
    path = tmp_path / "bad.obj"
    path.write_text(text)
    _error(exc, path, part)


def test_bad_options_and_files_are_refused(tmp_path):
    path = squares_obj(tmp_path / "s.obj")
    _error(BoltInputError, path, "unknown fabric", fabric="velvet")
    _error(BoltInputError, path, "tolerance", tolerance=0.0)
    _error(FileFormatError, tmp_path / "missing.obj", "no such file")
    (tmp_path / "s.fbx").write_text("x")
    _error(FileFormatError, tmp_path / "s.fbx", "unknown DCC file type")


def test_usd_without_uvs_or_with_quads_is_refused(tmp_path):
    from pxr import Usd, UsdGeom, Vt

    for name, counts, st in (("nouv", [3, 3], False), ("quad", [4], True)):
        stage = Usd.Stage.CreateNew(str(tmp_path / f"{name}.usda"))
        m = UsdGeom.Mesh.Define(stage, "/G")
        m.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (0.2, 0, 0), (0.2, 0.2, 0), (0, 0.2, 0)]))
        m.CreateFaceVertexCountsAttr(Vt.IntArray(counts))
        m.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2, 0, 2, 3] if len(counts) == 2 else [0, 1, 2, 3]))
        if st:
            from pxr import Sdf

            pv = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
            pv.Set(Vt.Vec2fArray([(0, 0), (0.2, 0), (0.2, 0.2), (0, 0.2)]))
        stage.Save()
    _error(PatternError, tmp_path / "nouv.usda", "no 'st' primvar", "prim /G")
    _error(FileFormatError, tmp_path / "quad.usda", "triangles only")


def test_unwelded_copies_within_the_tolerance_are_sewn(tmp_path):
    """Some exporters write each panel's vertices separately: seam copies are only close in 3D."""
    original = tube_garment()
    uv = dcc_layout(original, layout=True)
    jitter = np.random.default_rng(0).uniform(-3e-6, 3e-6, original.vertices.shape)
    lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in original.vertices + jitter]
    lines += [f"vt {float(a)!r} {float(b)!r}" for a, b in uv]
    for i, panel in enumerate(original.panels):
        lines.append(f"o {panel.name}")
        faces = original.triangles[original.triangle_panel == i]
        lines += ["f " + " ".join(f"{t + 1}/{t + 1}" for t in tri) for tri in faces]
    path = tmp_path / "unwelded.obj"
    path.write_text("\n".join(lines) + "\n")
    g = read_dcc_garment(path).garment
    dist, match = cKDTree(uv).query(g.pattern)
    assert dist.max() < 1e-9 and len(np.unique(match)) == g.vertex_count == original.vertex_count
    pairs = {frozenset((int(match[a]), int(match[b]))) for a, b in g.seam_pairs}
    assert pairs == {frozenset(p) for p in original.seam_pairs.tolist()}
    # the tolerance is a distance: below the jitter nothing is sewn
    _error(SeamError, path, "no seams found", tolerance=1e-7)


def test_usd_with_one_prim_per_panel_in_centimetres_z_up(tmp_path):
    from pxr import Sdf, Usd, UsdGeom, Vt

    original = tube_garment()
    uv = dcc_layout(original, layout=True)
    stage = Usd.Stage.CreateNew(str(tmp_path / "panels.usda"))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    for i, panel in enumerate(original.panels):
        faces = original.triangles[original.triangle_panel == i]
        used = np.unique(faces)
        local = np.searchsorted(used, faces)
        y_up = original.vertices[used] * 100.0
        z_up = np.stack([y_up[:, 0], -y_up[:, 2], y_up[:, 1]], axis=1)  # Bolt (x, y, z) -> Z-up (x, -z, y)
        m = UsdGeom.Mesh.Define(stage, f"/Garment/{panel.name}")
        m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(z_up.astype(np.float32)))
        m.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), 3, np.int32)))
        m.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(local.reshape(-1).astype(np.int32)))
        st = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying)
        st.Set(Vt.Vec2fArray.FromNumpy((uv[faces] * 100.0).reshape(-1, 2).astype(np.float32)))
    stage.Save()
    imported = read_dcc_garment(tmp_path / "panels.usda")
    g = imported.garment
    assert imported.metres_per_unit == pytest.approx(0.01) and imported.pattern_metres_per_unit == 0.01
    assert any("Z-up" in n for n in imported.notes)
    assert [p.name for p in g.panels] == ["front", "back"]
    assert len(g.seams) == 2 and all(len(s.side_a) == 9 for s in g.seams)
    dist, match = cKDTree(uv).query(g.pattern)
    assert dist.max() < 1e-6
    assert np.abs(g.vertices - original.vertices[match]).max() < 1e-6  # back in metres, +Y up


def test_a_mirrored_island_is_imported_with_a_note(tmp_path):
    path = squares_obj(tmp_path / "mirror.obj", b_uv_scale=-1.0, uv_offset=(0.6, 0.0))
    imported = read_dcc_garment(path)
    assert any("'back' is mirrored" in n for n in imported.notes)
    (seam,) = imported.garment.seams
    assert np.allclose(imported.garment.vertices[seam.side_a], imported.garment.vertices[seam.side_b])


def _usd(path, *, counts=(3, 3), indices=(0, 1, 2, 0, 2, 3), interpolation="faceVarying", st_count=6, mesh=True):
    from pxr import Sdf, Usd, UsdGeom, Vt

    stage = Usd.Stage.CreateNew(str(path))
    if not mesh:
        UsdGeom.Xform.Define(stage, "/Empty")
        stage.Save()
        return path
    m = UsdGeom.Mesh.Define(stage, "/G")
    m.CreatePointsAttr(Vt.Vec3fArray([(0, 0, 0), (0.2, 0, 0), (0.2, 0.2, 0), (0, 0.2, 0)]))
    m.CreateFaceVertexCountsAttr(Vt.IntArray(list(counts)))
    m.CreateFaceVertexIndicesAttr(Vt.IntArray(list(indices)))
    pv = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, interpolation)
    pv.Set(Vt.Vec2fArray([(0.1 * k, 0.05 * k * k) for k in range(st_count)]))
    stage.Save()
    return path


@pytest.mark.parametrize("options, exc, part", [
    ({"mesh": False}, FileFormatError, "no UsdGeom.Mesh"),
    ({"counts": (), "indices": ()}, FileFormatError, "no faces"),
    ({"indices": (0, 1, 2, 0, 2, 7)}, FileFormatError, "faceVertexIndices"),
    ({"st_count": 5}, PatternError, "faceVarying interpolation and 5 values"),
    ({"interpolation": "uniform", "st_count": 2}, PatternError, "uniform interpolation"),
])
def test_malformed_usd_is_refused(tmp_path, options, exc, part):
    _error(exc, _usd(tmp_path / "bad.usda", **options), part)


def test_unreadable_usd_and_empty_obj_and_bad_units_are_refused(tmp_path):
    (tmp_path / "junk.usda").write_text("#usda 1.0\n( this is not usd\n")
    _error(FileFormatError, tmp_path / "junk.usda", "USD cannot open")
    (tmp_path / "empty.obj").write_text("v 0 0 0\nvt 0 0\n")
    _error(FileFormatError, tmp_path / "empty.obj", "no faces")
    path = squares_obj(tmp_path / "s.obj")
    _error(UnitsError, path, "positive number", units=-1.0)


# -- the sidecar: Bolt's own DCC files read back whole ------------------------------------------


def _demo(name):
    from importlib.resources import files

    from bolt.io import read_garment

    return read_garment(files("bolt.data") / f"demo-{name}.bolt.json")


def _same_garment(back, original, *, pattern_atol):
    from bolt.io.garment_file import garment_metadata

    assert garment_metadata(back) == garment_metadata(original)   # name, layer, fabrics, panels, seams
    assert np.array_equal(back.triangles, original.triangles)
    assert np.array_equal(back.triangle_panel, original.triangle_panel)
    assert np.abs(back.pattern - original.pattern).max() <= pattern_atol


@pytest.mark.parametrize("name", ["trousers", "hi-vis-vest"])
def test_native_dcc_obj_dcc_usd_native_round_trip_is_lossless(tmp_path, name):
    """Seams (13 on the trousers, outseam and hip seam apart), labels, layer, fabrics and colours,
    grain and the pattern's place survive every trip; only the DCC form's welding moves points."""
    from bolt.io import read_garment, write_garment
    from bolt.io.obj import sidecar_path
    from bolt.patterns.dcc import _welded

    original = _demo(name)
    points, point_of = _welded(original)
    write_dcc_obj(tmp_path / "g.obj", original, layout=True, units="cm")
    assert sidecar_path(tmp_path / "g.obj").is_file()
    first = read_dcc_garment(tmp_path / "g.obj")
    assert "restored from its sidecar" in first.notes[0]
    _same_garment(first.garment, original, pattern_atol=1e-12)
    assert np.abs(first.garment.vertices - points[point_of]).max() < 1e-12   # welded seams, nothing else moved
    write_dcc_usd(tmp_path / "g.usdc", first.garment)
    second = read_dcc_garment(tmp_path / "g.usdc").garment
    _same_garment(second, original, pattern_atol=1e-6)                      # USD stores float32
    assert np.abs(second.vertices - points[point_of]).max() < 1e-6
    write_garment(tmp_path / "g.bolt.json", second)
    _same_garment(read_garment(tmp_path / "g.bolt.json"), original, pattern_atol=1e-6)


def test_dcc_sidecar_overrides_and_plain_import_without_it(tmp_path):
    from bolt.io.obj import sidecar_path

    original = _demo("trousers")
    write_dcc_obj(tmp_path / "t.obj", original)
    back = read_dcc_garment(tmp_path / "t.obj", name="jeans", layer=3, fabric="spandex").garment
    assert (back.name, back.layer, {p.fabric.name for p in back.panels}) == ("jeans", 3, {"spandex"})
    assert len(back.seams) == len(original.seams)
    sidecar_path(tmp_path / "t.obj").unlink()      # a plain DCC export: seams recovered from the welding
    plain = read_dcc_garment(tmp_path / "t.obj")
    assert plain.garment.layer == 0 and len(plain.garment.seams) == 11   # outseam and hip seam chained
    assert not any("sidecar" in n for n in plain.notes)


def test_stale_or_broken_dcc_sidecar_is_refused(tmp_path):
    from bolt.io import read_garment_obj
    from bolt.io.obj import sidecar_path

    original = _demo("hi-vis-vest")
    path = tmp_path / "v.obj"
    write_dcc_obj(path, original)
    lines = path.read_text().splitlines()
    faces = [k for k, line in enumerate(lines) if line.startswith("f ")]
    a, b = faces[0], faces[-1]
    lines[a], lines[b] = lines[b], lines[a]           # re-ordered faces: the sidecar's numbers no longer fit
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match="not those its sidecar was written for") as err:
        read_dcc_garment(path)
    assert "remove the sidecar" in err.value.fix and "v.bolt-sidecar.json" in err.value.element
    write_dcc_obj(path, original)
    sidecar_path(path).write_text("{not json")
    with pytest.raises(FileFormatError, match="not valid JSON"):
        read_dcc_garment(path)
    sidecar_path(path).write_text('{"format": "something-else"}')
    with pytest.raises(FileFormatError, match="not a bolt-garment-dcc-sidecar"):
        read_dcc_garment(path)
    # a panel offset lost: the UVs cannot be put back at their pattern coordinates
    write_dcc_obj(path, original, layout=True)
    meta = json.loads(sidecar_path(path).read_text())
    meta["panel_offsets"] = meta["panel_offsets"][:-1]
    sidecar_path(path).write_text(json.dumps(meta))
    with pytest.raises(FileFormatError, match="panel offsets for") as err:
        read_dcc_garment(path)
    assert err.value.element == "panel_offsets"
    # the native OBJ reader points at the DCC importer instead of guessing
    write_dcc_obj(tmp_path / "s.obj", tube_garment(), layout=True)
    with pytest.raises((FileFormatError, PatternError), match="DCC"):
        read_garment_obj(tmp_path / "s.obj")
