"""GarmentCode import: both published samples convert (cm → m, curvature, stitches), are placed
clear of an Anny body and sew onto it cleanly; malformed files are rejected with a typed error
naming the file, the panel, edge or stitch, and the fix."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bolt.metrics import body_penetration, mesh_intersections
from bolt.model import BoltInputError, FileFormatError, PatternError, UnitsError
from bolt.patterns import garmentcode_to_pattern, mesh_pattern, read_garmentcode
from bolt.patterns.garmentcode import signed_area

DATA = Path(__file__).resolve().parent.parent / "data" / "garmentcode"
SAMPLES = {"shirt_mean": (8, 18), "dress_pencil": (6, 23)}


def _spec(name):
    return json.loads((DATA / f"{name}_specification.json").read_text())


@pytest.mark.parametrize("name", SAMPLES)
def test_samples_import_with_their_panels_and_stitches(name):
    spec = _spec(name)
    result = read_garmentcode(DATA / f"{name}_specification.json")
    pattern = result.pattern
    panels, stitches = SAMPLES[name]
    assert len(pattern.panels) == panels and len(pattern.seams) == stitches
    for gc_name, gc in spec["pattern"]["panels"].items():
        panel = pattern.panel(gc_name)
        verts = np.asarray(gc["vertices"]) / 100.0
        starts = np.array([e.start for e in panel.edges])
        sign = -1.0 if gc_name in result.mirrored else 1.0
        assert np.allclose(starts[:, 0], sign * verts[[e["endpoints"][0] for e in gc["edges"]], 0], atol=1e-12)
        assert np.allclose(starts[:, 1], verts[[e["endpoints"][0] for e in gc["edges"]], 1], atol=1e-12)
        # a panel whose outline (curves included) GarmentCode lists clockwise (seen from the
        # front: a back panel) is the one mirrored
        gc_outline = [e.transformed(np.diag([sign, 1.0]), np.zeros(2)) for e in panel.edges]
        assert (signed_area(gc_outline) < 0) == (gc_name in result.mirrored)
        assert panel.area > 0
    assert all("torso" in m or "back" in m or "_b" in m for m in result.mirrored)


def test_relative_bezier_controls_convert_to_absolute_metres():
    spec = _spec("shirt_mean")
    gc = spec["pattern"]["panels"]["left_ftorso"]
    k = next(i for i, e in enumerate(gc["edges"]) if e.get("curvature", {}).get("type") == "quadratic")
    e = gc["edges"][k]
    start, end = (np.asarray(gc["vertices"][i]) / 100 for i in e["endpoints"])
    t, n = e["curvature"]["params"][0]
    d = end - start
    expected = start + t * d + n * np.array([-d[1], d[0]])
    edge = read_garmentcode(DATA / "shirt_mean_specification.json").pattern.panel("left_ftorso").edges[k]
    assert edge.kind == "quadratic" and np.allclose(edge.controls[0], expected, atol=1e-12)


def test_circle_curvature_becomes_an_arc_of_the_given_radius():
    # a square panel whose top edge is a GarmentCode circle arc of radius 30 cm, bulging outward
    spec = {"properties": {"curvature_coords": "relative", "units_in_meter": 100},
            "pattern": {"panels": {"p": {"translation": [0, 100, 20], "rotation": [0, 0, 0],
                                         "vertices": [[0, 0], [40, 0], [40, 40], [0, 40]],
                                         "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2]},
                                                   {"endpoints": [2, 3], "curvature": {"type": "circle",
                                                                                      "params": [30, 0, 1]}},
                                                   {"endpoints": [3, 0]}]}},
                        "stitches": []}}
    edge = garmentcode_to_pattern(spec, allow_no_stitches=True).pattern.panel("p").edges[2]
    half = 0.2
    theta = 2 * np.arcsin(half / 0.3)
    assert edge.kind == "arc" and edge.length == pytest.approx(0.3 * theta, rel=1e-9)
    mid = edge.points_at_fractions([0.5])[0]
    sagitta = 0.3 - np.sqrt(0.3**2 - half**2)
    # "right" of the edge running from (40, 40) to (0, 40) is +v: outside the square
    assert mid[1] == pytest.approx(0.4 + sagitta, abs=1e-9)


@pytest.mark.parametrize("wrap", [True, False])
@pytest.mark.parametrize("name", SAMPLES)
def test_samples_mesh_with_exact_pairs_and_are_placed_clear_of_the_body(name, wrap, female_body):
    result = read_garmentcode(DATA / f"{name}_specification.json", body=female_body, wrap=wrap)
    parts = {p.placement.part for p in result.pattern.panels}
    if not wrap:
        assert parts == {"rigid"}
    else:
        assert parts == ({"torso", "arm.L", "arm.R"} if name == "shirt_mean" else {"torso"})
    garment, _ = mesh_pattern(result.pattern, edge_length=0.025, body=female_body)
    assert len(garment.seams) == SAMPLES[name][1]
    assert all(len(s.side_a) == len(s.side_b) for s in garment.seams)
    pen = body_penetration(female_body.vertices, female_body.faces, garment.vertices)
    assert pen.count == 0
    assert len(mesh_intersections(garment.vertices, garment.triangles, female_body.vertices, female_body.faces)) == 0
    # stitches were oriented so that their sides' 3D end points face each other (a seam shorter
    # than two mesh edges has its ends too close together to tell its orientation by them)
    for seam in garment.seams:
        a, b = garment.vertices[seam.side_a], garment.vertices[seam.side_b]
        if np.linalg.norm(a[0] - a[-1]) < 2 * 0.025:
            continue
        straight = np.linalg.norm(a[[0, -1]] - b[[0, -1]], axis=1).sum()
        crossed = np.linalg.norm(a[[0, -1]] - b[[-1, 0]], axis=1).sum()
        assert straight <= crossed + 1e-9


@pytest.mark.parametrize("name", SAMPLES)
def test_wrapped_panels_bring_their_seams_closer_than_flat_ones(name, female_body):
    gaps = {}
    for wrap in (True, False):
        pattern = read_garmentcode(DATA / f"{name}_specification.json", body=female_body, wrap=wrap).pattern
        garment, _ = mesh_pattern(pattern, edge_length=0.03, body=female_body)
        gaps[wrap] = max(np.linalg.norm(garment.vertices[s.side_a] - garment.vertices[s.side_b], axis=1).max()
                         for s in garment.seams)
    assert gaps[True] < 0.2 < gaps[False]


def test_a_turned_sleeve_keeps_its_shape_and_its_stitch_lengths():
    from bolt.bodies import make_preset

    body = make_preset("female-average")
    flat = read_garmentcode(DATA / "shirt_mean_specification.json").pattern
    turned = read_garmentcode(DATA / "shirt_mean_specification.json", body=body).pattern
    for name in ("left_sleeve_f", "left_sleeve_b", "right_sleeve_f", "right_sleeve_b"):
        a, b = flat.panel(name), turned.panel(name)
        assert b.placement.part == f"arm.{name[0].upper()}"
        assert b.area == pytest.approx(a.area, rel=1e-12)
        assert [e.length for e in b.edges] == pytest.approx([e.length for e in a.edges], rel=1e-12)
        # +v runs up the arm: the cap (sewn to the torso) is at the top of the turned panel
        cap = max(b.edges, key=lambda e: e.polyline()[:, 1].mean())
        assert any(s.a.panel == name and s.a.edge == cap.name and "torso" in s.b.panel for s in turned.seams)


def test_dress_darts_and_gathered_stitches_are_reported():
    result = read_garmentcode(DATA / "dress_pencil_specification.json")
    darts = [s for s in result.pattern.seams if s.a.panel == s.b.panel]
    assert len(darts) == 4 and all(s.b.reverse for s in darts)
    gathering = [n for n in result.notes if "held while sewing" not in n]
    assert gathering and all("gathering ratio" in n for n in gathering)
    gathered = [s for s in result.pattern.seams if s.gathering != 1.0]
    assert len(gathered) == len(gathering)
    for s in gathered:
        la, lb = result.pattern.side_length(s.a), result.pattern.side_length(s.b)
        assert la == pytest.approx(s.gathering * lb, rel=1e-12)


@pytest.mark.parametrize("name", SAMPLES)
def test_samples_sew_onto_the_average_female_body(name, female_body):
    """Parts 6 and 9: imported and sewn at the default edge length, nothing inside the body, no
    intersection of the cloth with itself or with the body, seams closed by the simulation.  The
    shirt's sleeves pass through the torso panels while its seams close (90 pairs): the
    untangling takes them out before the garment settles."""
    from bolt.patterns.sew import sew_pattern

    sewn = sew_pattern(read_garmentcode(DATA / f"{name}_specification.json", body=female_body).pattern, female_body)
    rep, g = sewn.report, sewn.garment
    assert rep["penetration"]["count"] == 0
    assert rep["self_intersections"] == 0
    assert len(mesh_intersections(g.vertices, g.triangles, female_body.vertices, female_body.faces)) == 0
    assert rep["seam_gap_max_m"] <= 1e-3 and rep["sewing"]["gap_before_snap_m"] <= 1e-3
    assert rep["sewing"]["settling"]["settled"]


def test_malformed_garmentcode_files_are_rejected(tmp_path):
    bad = tmp_path / "x_specification.json"
    bad.write_text(json.dumps({"pattern": {}}))
    with pytest.raises(FileFormatError, match="not a GarmentCode"):
        read_garmentcode(bad)
    spec = _spec("shirt_mean")
    spec["pattern"]["panels"]["left_ftorso"]["edges"][1]["curvature"] = {"type": "nurbs", "params": []}
    bad.write_text(json.dumps(spec))
    with pytest.raises(FileFormatError, match="unknown curvature type"):
        read_garmentcode(bad)
    spec = _spec("shirt_mean")
    spec["pattern"]["stitches"][0][0]["edge"] = 99
    bad.write_text(json.dumps(spec))
    with pytest.raises(FileFormatError, match="names edge 99"):
        read_garmentcode(bad)
    with pytest.raises(FileFormatError, match="does not exist"):
        read_garmentcode(tmp_path / "missing.json")


# -- refusals: each bad spec is built from the good shirt --------------------------------------


def _refused(tmp_path, spec, error, *parts, **options):
    """Write ``spec``, read it, and check the typed error names the file, ``parts`` and a fix."""
    path = tmp_path / "bad_specification.json"
    path.write_text(json.dumps(spec))
    with pytest.raises(error) as info:
        read_garmentcode(path, **options)
    message = str(info.value)
    assert isinstance(info.value, BoltInputError)
    assert str(path) in message and "Fix:" in message
    for part in parts:
        assert part in message, (part, message)
    return message


@pytest.mark.parametrize("key", ["vertices", "edges"])
def test_a_panel_without_vertices_or_edges_is_refused(tmp_path, key):
    spec = _spec("shirt_mean")
    del spec["pattern"]["panels"]["left_ftorso"][key]
    _refused(tmp_path, spec, FileFormatError, "panel 'left_ftorso'", f"no '{key}'")


@pytest.mark.parametrize("vertex", [[1.0, "a"], [1.0, 2.0, 3.0], 5.0, [float("nan"), 1.0], [True, 1.0]])
def test_a_vertex_that_is_not_two_numbers_is_refused(tmp_path, vertex):
    spec = _spec("shirt_mean")
    spec["pattern"]["panels"]["left_ftorso"]["vertices"][3] = vertex
    _refused(tmp_path, spec, FileFormatError, "panel 'left_ftorso' vertex 3", "not two finite numbers", "[x, y]")


def test_a_spec_without_stitches_is_refused(tmp_path):
    spec = _spec("shirt_mean")
    del spec["pattern"]["stitches"]
    _refused(tmp_path, spec, FileFormatError, "pattern.stitches", "missing", "no seams")
    # allow_no_stitches is for an explicit empty list only
    _refused(tmp_path, spec, FileFormatError, "pattern.stitches", "missing", allow_no_stitches=True)


def test_an_empty_stitch_list_is_refused_unless_allowed(tmp_path):
    spec = _spec("shirt_mean")
    spec["pattern"]["stitches"] = []
    _refused(tmp_path, spec, FileFormatError, "pattern.stitches", "empty", "allow_no_stitches=True")
    path = tmp_path / "loose_specification.json"
    path.write_text(json.dumps(spec))
    pattern = read_garmentcode(path, allow_no_stitches=True).pattern
    assert len(pattern.panels) == 8 and pattern.seams == ()


@pytest.mark.parametrize("broken", ["no properties", "no units_in_meter"])
def test_a_spec_without_units_is_refused_not_guessed(tmp_path, broken):
    spec = _spec("shirt_mean")
    if broken == "no properties":
        del spec["properties"]
    else:
        del spec["properties"]["units_in_meter"]
    _refused(tmp_path, spec, FileFormatError, "properties.units_in_meter", "missing", '"units_in_meter": 100')


def test_a_zero_length_edge_names_the_panel_edge_and_vertices(tmp_path):
    spec = _spec("shirt_mean")
    panel = spec["pattern"]["panels"]["left_ftorso"]
    i, j = panel["edges"][2]["endpoints"]
    panel["vertices"][j] = list(panel["vertices"][i])
    _refused(tmp_path, spec, PatternError, f"panel 'left_ftorso' edge 2 (vertices {i} -> {j})", "zero-length edge",
             "remove the edge")


def test_a_stitch_to_a_missing_edge_or_panel_names_the_stitch_and_the_range(tmp_path):
    spec = _spec("shirt_mean")
    side = spec["pattern"]["stitches"][4][1]
    n = len(spec["pattern"]["panels"][side["panel"]]["edges"])
    side["edge"] = 99
    _refused(tmp_path, spec, FileFormatError, f"stitch 4 (panel {side['panel']!r} edge 99)",
             f"which has {n} edges", f"from 0 to {n - 1}")
    side["edge"], side["panel"] = 0, "nope"
    _refused(tmp_path, spec, FileFormatError, "stitch 4", "panel 'nope'", "use one of the panels", "left_ftorso")
    spec = _spec("shirt_mean")
    spec["pattern"]["stitches"][2].append("inside_out")
    _refused(tmp_path, spec, FileFormatError, "stitch 2", "'inside_out'", "right_wrong")


@pytest.mark.parametrize(("units", "parts"), [
    (1, ("panel is", "no garment panel is larger than 3 m", "centimetres",
         "set properties.units_in_meter to 100")),
    (10000, ("the whole pattern is tiny", "smaller than 2 cm", "centimetres", "set properties.units_in_meter to 100")),
    (10, ("no garment panel is larger than 3 m", "centimetres", "units_in_meter to 100")),
])
def test_absurd_units_are_refused_with_the_panel_size_and_the_units_fix(tmp_path, units, parts):
    spec = _spec("shirt_mean")
    spec["properties"]["units_in_meter"] = units
    message = _refused(tmp_path, spec, UnitsError, f"units_in_meter {units}", *parts)
    # the measured size of the largest panel (right_ftorso, 46 cm across) and what it would become
    assert "'right_ftorso'" in message and "would then be 46 cm across" in message


def test_the_unit_bounds_leave_the_samples_alone():
    for name in SAMPLES:
        read_garmentcode(DATA / f"{name}_specification.json")


@pytest.mark.parametrize(("design", "hangs_from", "gc_height"), [
    ("rand_s01112", "waist", 1.0877),  # a skirt: its top edge is at GarmentCode's waist, y = 108.8 cm
    ("rand_s01025", "waist", 1.0949),  # pants: their waist 0.7 cm above it
    ("rand_s01184", "neck", 1.4082),   # a top: its shoulders 0.6 cm below GarmentCode's usual
])
@pytest.mark.parametrize("body", ["female_body", "obese_body"])
def test_a_design_is_placed_at_the_landmark_it_hangs_from(design, hangs_from, gc_height, body, request):
    """GarmentCode's heights are on its own body; on another body the design keeps its layout
    (its panels are not graded) and is shifted so that it hangs from the same landmark: the neck
    for a design reaching above the bust line, else the waist.  Scaling the heights by the bodies'
    heights (what the import did before) put female-average's skirts 3.2 cm below her waist."""
    from bolt.patterns.garmentcode import GC_SHOULDER_HEIGHT, GC_WAIST_HEIGHT

    b = request.getfixturevalue(body)
    imported = read_garmentcode(DATA / "corpus" / design / f"{design}_specification.json", body=b)
    garment, _ = mesh_pattern(imported.pattern, edge_length=0.03, body=b)
    anchor = {"waist": GC_WAIST_HEIGHT, "neck": GC_SHOULDER_HEIGHT}[hangs_from]
    expected_top = b.landmarks[hangs_from][1] + (gc_height - anchor)
    # the wrap round the torso curves the panel's top edge a little up or down at the sides
    assert garment.vertices[:, 1].max() == pytest.approx(expected_top, abs=0.01)
    from bolt.patterns.placement import hanging_heights

    # shifted, not stretched: each panel spans the heights it spans as it hangs (its pattern v, or
    # for a circle skirt's sector the distance from its waist cut to its hem); a trouser piece's
    # tube round the leg is square to the leg, which slants, and spans a little more
    flat = read_garmentcode(DATA / "corpus" / design / f"{design}_specification.json").pattern
    spans = {p.name: np.ptp(hanging_heights(p, p.outline)) for p in flat.panels}
    parts = {p.name: p.placement.part for p in imported.pattern.panels}
    for i, panel in enumerate(garment.panels):
        span = np.ptp(garment.vertices[garment.vertex_panel == i, 1])
        if parts[panel.name].startswith("leg."):
            assert spans[panel.name] - 0.005 < span < spans[panel.name] + 0.04
        else:
            assert span == pytest.approx(spans[panel.name], abs=0.005)


def test_pieces_are_labelled_by_what_they_are_not_by_the_body_part_they_cover():
    """GarmentCode's ``label`` is the body part a piece covers (its segmentation): the hood, the
    waistband and the bodice of rand_s01093 are all "body" there, its skirt panels "leg"."""
    imported = read_garmentcode(DATA / "corpus" / "rand_s01093" / "rand_s01093_specification.json")
    labels = {p.name: p.label for p in imported.pattern.panels}
    assert labels["right_hood"] == labels["left_hood"] == "hood"
    assert labels["wb_front"] == labels["wb_back"] == "waistband"
    assert labels["skirt_front_1"] == labels["skirt_back"] == "skirt"
    assert (labels["right_ftorso"], labels["left_btorso"]) == ("front", "back")
    turtle = read_garmentcode(DATA / "corpus" / "rand_s01176" / "rand_s01176_specification.json")
    assert {p.label for p in turtle.pattern.panels if "collar" in p.name} == {"collar"}


@pytest.mark.parametrize("design, label, move", [("rand_s01176", "collar", -0.10), ("rand_s01093", "hood", 0.10)])
def test_a_folding_collar_or_a_hood_is_not_where_the_garment_hangs_from(female_body, design, label, move):
    """A turtle neck's free edge drops as the collar folds over, a hood's rises as it is worn up
    over the head: that is no slide.  The garment is judged by the neckline the collar or the
    hood is sewn to, which moves when the whole top does."""
    from bolt.metrics.gates import hanging_opening_shift

    pattern = read_garmentcode(DATA / "corpus" / design / f"{design}_specification.json", body=female_body).pattern
    placed, _ = mesh_pattern(pattern, edge_length=0.03, body=female_body)
    collar = np.array([p.label == label for p in placed.panels])[placed.vertex_panel]
    assert collar.any()
    folded = placed.with_vertices(placed.vertices + np.where(collar[:, None], [0.0, move, 0.0], 0.0))
    (top,) = hanging_opening_shift(placed, folded, female_body)
    sewn_on = np.unique(np.concatenate([s.side_a if not collar[s.side_a].all() else s.side_b for s in placed.seams
                                        if collar[s.side_a].all() != collar[s.side_b].all()]))
    assert top["shift_m"] < 1e-6 and top["vertices"] == len(sewn_on)
    assert top["height_m"] == pytest.approx(placed.vertices[sewn_on, 1].mean(), abs=1e-4)
    slid = placed.with_vertices(placed.vertices - [0.0, 0.08, 0.0])
    assert hanging_opening_shift(placed, slid, female_body)[0]["shift_m"] > 0.03  # over the gate


def test_sewn_torso_pieces_are_placed_where_they_meet(female_body):
    """GarmentCode lays pieces out apart: rand_s01151's waistband sits 5-6 cm above the skirt
    top it is sewn to, and closing that gap pulled the waistband, where the skirt hangs from,
    6.7 cm down.  The import moves the lower pieces to meet the top one, which stays at its
    landmark, and notes the moves."""
    design = "rand_s01151"
    imported = read_garmentcode(DATA / "corpus" / design / f"{design}_specification.json", body=female_body)
    assert any("moved up or down to meet" in n for n in imported.notes)
    placed, _ = mesh_pattern(imported.pattern, edge_length=0.03, body=female_body)
    for seam in placed.seams:
        names = {placed.panels[placed.vertex_panel[side[0]]].name for side in (seam.side_a, seam.side_b)}
        if names in ({"wb_front", "skirt_front"}, {"wb_back", "skirt_back"}):
            dy = placed.vertices[seam.side_a, 1].mean() - placed.vertices[seam.side_b, 1].mean()
            assert abs(dy) < 0.01, (names, dy)
    wb = np.array([p.name.startswith("wb_") for p in placed.panels])[placed.vertex_panel]
    assert placed.vertices[wb, 1].max() == pytest.approx(placed.vertices[:, 1].max())
    # the waistband, at the top, kept its place: its top edge at the body's waist
    assert placed.vertices[wb, 1].max() == pytest.approx(female_body.landmarks["waist"][1], abs=0.01)


@pytest.mark.parametrize("design", ["rand_s01068", "rand_s01001"])
def test_garmentcodes_attached_edges_are_held_at_the_body_landmarks(design, female_body):
    """GarmentCode's simulator holds the edges it labels ``lower_interface``, ``strapless_top``
    and ``left_collar`` / ``right_collar`` at the body while sewing: each becomes a hold, and on
    the body a plane at the landmark, with a stiffness in proportion to the held length."""
    from collections import Counter

    from bolt.patterns.garmentcode import GC_HOLD_LABELS
    from bolt.patterns.sew import HOLD_STIFFNESS, NECK_HALF_WIDTH, UNDERARM_FRACTION, body_holds

    path = DATA / "corpus" / design / f"{design}_specification.json"
    spec = json.loads(path.read_text())
    labelled = Counter(GC_HOLD_LABELS[e["label"]] for p in spec["pattern"]["panels"].values() for e in p["edges"]
                       if e.get("label") in GC_HOLD_LABELS)
    imported = read_garmentcode(path, body=female_body)
    assert Counter(h.kind for h in imported.pattern.holds) == labelled and labelled
    assert any("held while sewing" in n for n in imported.notes)
    garment, info = mesh_pattern(imported.pattern, edge_length=0.03, body=female_body)
    holds = body_holds(imported.pattern, garment, info, female_body)
    lm = female_body.landmarks
    level = {"waist": lm["waist"][1], "underarm": lm["neck"][1] - UNDERARM_FRACTION * (lm["neck"][1] - lm["bust"][1])}
    at = {int(v): (n, d) for v, n, d in zip(holds.vertices, holds.normals, holds.offsets)}
    for h in imported.pattern.holds:
        ids = info.edge_vertices[(h.panel, h.edge)]
        normals = np.array([at[int(v)][0] for v in ids])
        offsets = np.array([at[int(v)][1] for v in ids])
        placed = garment.vertices[ids]
        if h.kind in level:  # not below the landmark's height, nor below where it is placed
            assert np.allclose(normals, [0.0, 1.0, 0.0])
            assert np.allclose(offsets, np.minimum(level[h.kind], placed[:, 1]))
        else:  # a neckline not farther out than the side of the neck, nor than where it is placed
            side = 1.0 if h.kind == "neck.L" else -1.0
            assert np.allclose(normals, [-side, 0.0, 0.0])
            limit = -side * offsets  # x <= limit on the left, x >= limit on the right
            neck = lm["neck"][0] + side * NECK_HALF_WIDTH * female_body.measurements["shoulder_width"]
            assert np.allclose(side * limit, np.maximum(side * neck, side * placed[:, 0]))
    assert holds.distances(garment.vertices).min() >= -1e-9  # the placed garment is not pulled
    # heights are held both ways (a tight waistband rides up while the seams close), necklines one way
    assert (holds.two_sided == (holds.normals[:, 1] > 0)).all()
    # this dress hangs from its shoulders: its waist seam is placed below this shorter body's waist
    if design == "rand_s01001":
        assert holds.offsets[holds.normals[:, 1] > 0].max() < lm["waist"][1] - 0.03
    held_length = sum(imported.pattern.panel(h.panel).edge(h.edge).length for h in imported.pattern.holds)
    assert holds.stiffness.sum() == pytest.approx(HOLD_STIFFNESS * held_length, rel=0.03)
    assert lm["bust"][1] < level["underarm"] < lm["neck"][1]


def test_holds_need_the_landmarks_they_hold_at(female_body):
    import dataclasses

    from bolt.patterns.sew import body_holds

    path = DATA / "corpus" / "rand_s01068" / "rand_s01068_specification.json"
    imported = read_garmentcode(path, body=female_body)
    garment, info = mesh_pattern(imported.pattern, edge_length=0.03, body=female_body)
    bare = dataclasses.replace(female_body, landmarks={k: v for k, v in female_body.landmarks.items() if k != "waist"})
    with pytest.raises(BoltInputError, match="no landmark 'waist'"):
        body_holds(imported.pattern, garment, info, bare)
    # a neckline is held by the shoulder width: a body without that measurement is refused, not guessed
    path = DATA / "corpus" / "rand_s01001" / "rand_s01001_specification.json"
    imported = read_garmentcode(path, body=female_body)
    garment, info = mesh_pattern(imported.pattern, edge_length=0.03, body=female_body)
    narrow = dataclasses.replace(female_body, measurements={k: v for k, v in female_body.measurements.items()
                                                            if k != "shoulder_width"})
    with pytest.raises(BoltInputError, match="no measurement 'shoulder_width'"):
        body_holds(imported.pattern, garment, info, narrow)


def _pinched_sides(pattern, shortest=0.10):
    """Seam sides (an outline edge) whose two ends the seams join into one point, for sides
    shorter than ``shortest`` [m]: a loop that short is no opening (a cuff is ≥ 15 cm round) but
    an edge pinched shut by a stitch running the wrong way."""
    parent = {}

    def find(x):
        while parent.setdefault(x, x) != x:
            x = parent[x]
        return x

    def ends(side):
        panel = pattern.panel(side.panel)
        k = panel.edge_index(side.edge)
        a, b = (panel.name, k), (panel.name, (k + 1) % len(panel.edges))
        return (b, a) if side.reverse else (a, b)

    for seam in pattern.seams:
        if seam.b.edge is None:
            continue
        for u, v in zip(ends(seam.a), ends(seam.b)):
            parent[find(u)] = find(v)
    pinched = []
    for seam in pattern.seams:
        for side in (seam.a, seam.b):
            if side.edge is None:
                continue
            u, v = ends(side)
            if find(u) == find(v) and pattern.panel(side.panel).edge(side.edge).length < shortest:
                pinched.append((seam.name, side.panel, side.edge))
    return pinched


def test_stitches_run_as_garmentcode_sews_them_and_pinch_no_edge():
    """GarmentCode's simulator sews a stitch's first side's end to its second side's start (its
    ``swap``; start to start for "right_wrong").  Guessing the direction from the 3D layout
    instead turned 24 of the corpus's 1,083 stitches round, welding both ends of short sides
    into one point: a waistband section of rand_s01056, a pant cuff of rand_s01025."""
    checked = 0
    for spec in sorted((DATA / "corpus").glob("*/*_specification.json")):
        stitches = json.loads(spec.read_text())["pattern"]["stitches"]
        pattern = read_garmentcode(spec).pattern
        for seam, st in zip(pattern.seams, stitches):
            assert seam.b.reverse == (len(st) == 2), (spec.name, seam.name)
        assert _pinched_sides(pattern) == [], spec.name
        checked += 1
    assert checked == 40
