"""GarmentCode corpus: 40 random designs from GarmentCode's own sampler (tests/data/garmentcode/
corpus, MIT) all import into valid patterns, run counter-clockwise, keep GarmentCode's 3D
placement exactly (the mirrored skirt and waistband backs included), sew sides of matching
lengths and mesh (at a coarse 5 cm edge, to keep the 40 designs to seconds)."""

from __future__ import annotations

import csv
import functools
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bolt.patterns import mesh_pattern, read_garmentcode
from bolt.patterns.garmentcode import signed_area
from bolt.patterns.pattern import SEAM_LENGTH_REL

CORPUS = Path(__file__).resolve().parent.parent / "data" / "garmentcode" / "corpus"
SPECS = sorted(CORPUS.glob("rand_s*/rand_s*_specification.json"))
#: the designs refused with "outline runs clockwise" while the mirror was decided from the
#: vertices alone (circle-skirt and waistband backs whose arcs wind against their vertices)
ONCE_REFUSED = {"rand_s01001", "rand_s01019", "rand_s01050", "rand_s01077", "rand_s01093", "rand_s01106",
                "rand_s01152", "rand_s01183"}


def test_the_corpus_holds_the_40_designs_of_its_index():
    with (CORPUS / "index.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 40 == len(SPECS)
    assert sorted(r["file"] for r in rows) == [p.relative_to(CORPUS).as_posix() for p in SPECS]


@functools.lru_cache(maxsize=None)
def _flat(path):
    """The design imported without a body or torso wrap: GarmentCode's rigid placements."""
    return read_garmentcode(path, wrap=False)


def _gc_to_3d(gc, points_cm):
    """GarmentCode's own placement (pattern/core.py _point_in_3D): R_xyz · (x, y, 0) + t, in metres."""
    p = np.c_[np.asarray(points_cm, dtype=np.float64), np.zeros(len(points_cm))] / 100.0
    return Rotation.from_euler("xyz", gc["rotation"], degrees=True).apply(p) + np.asarray(gc["translation"]) / 100.0


def _to_3d(panel, points):
    m = np.asarray(panel.placement.matrix)
    return np.c_[points, np.zeros(len(points)), np.ones(len(points))] @ m[:3].T


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.parent.name)
def test_corpus_design_imports_and_keeps_garmentcode_placement(path):
    spec = json.loads(path.read_text())
    gc_panels, stitches = spec["pattern"]["panels"], spec["pattern"]["stitches"]
    result = _flat(path)
    pattern = result.pattern
    assert sorted(p.name for p in pattern.panels) == sorted(gc_panels)
    assert len(pattern.seams) == len(stitches)
    if path.parent.name in ONCE_REFUSED:
        assert result.mirrored
    for panel in pattern.panels:
        gc = gc_panels[panel.name]
        # counter-clockwise, the exact area (curves included) and the validator's polyline agreeing
        assert panel.area > 0 and signed_area(panel.edges) == pytest.approx(panel.area, rel=0.01)
        # GarmentCode's 3D placement, unchanged by the mirror: vertices and Bézier controls
        assert panel.placement.part == "rigid"
        starts = np.array([e.start for e in panel.edges])
        first = [e["endpoints"][0] for e in gc["edges"]]
        np.testing.assert_allclose(_to_3d(panel, starts), _gc_to_3d(gc, np.asarray(gc["vertices"])[first]),
                                   atol=1e-6, rtol=0)
        for edge, e in zip(panel.edges, gc["edges"]):
            curv = e.get("curvature", {})
            if curv.get("type") in ("quadratic", "cubic"):
                a, b = (np.asarray(gc["vertices"][i], dtype=np.float64) for i in e["endpoints"])
                d = b - a
                controls = [a + t * d + k * np.array([-d[1], d[0]]) for t, k in curv["params"]]
                np.testing.assert_allclose(_to_3d(panel, edge.controls), _gc_to_3d(gc, controls), atol=1e-6, rtol=0)
        # the mirror is what makes an outline listed clockwise run counter-clockwise, and the 2D
        # face (u × v) of an unrotated panel then points away from the body, as GarmentCode's
        m = np.asarray(panel.placement.matrix)[:3, :3]
        assert (np.linalg.det(m) < 0) == (panel.name in result.mirrored)
        if np.allclose(gc["rotation"], 0.0):
            normal = np.sign(np.linalg.det(m)) * m[:, 2]
            assert normal[2] == pytest.approx(np.sign(gc["translation"][2]))
    # seams: the validator's length rule after the gathering ratio; notes for every ratio set
    # and every right_wrong stitch; darts (same-panel stitches) kept
    for seam in pattern.seams:
        la, lb = pattern.side_length(seam.a), seam.gathering * pattern.side_length(seam.b)
        assert abs(la - lb) / max(la, lb) <= SEAM_LENGTH_REL
    gathered = sum(s.gathering != 1.0 for s in pattern.seams)
    right_wrong = sum(len(st) == 3 and st[2] == "right_wrong" for st in stitches)
    assert sum("gathering ratio" in n for n in result.notes) == gathered
    assert sum("right_wrong" in n for n in result.notes) == right_wrong
    assert (sum(s.a.panel == s.b.panel for s in pattern.seams)
            == sum(st[0]["panel"] == st[1]["panel"] for st in stitches))


#: designs whose panels, laid side by side, ran 5.9-18.6 m (ruffled skirts of 1.3-1.7 m strips):
#: the flat layout mesh_pattern builds as a Garment was refused as not in metres (over 6 m) until
#: the panels were packed into a square sheet
LONG_LAYOUT = {"rand_s01016", "rand_s01029", "rand_s01077", "rand_s01089", "rand_s01093", "rand_s01106"}


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.parent.name)
def test_corpus_design_meshes_with_exact_seam_pairs(path):
    pattern = _flat(path).pattern
    garment, info = mesh_pattern(pattern, edge_length=0.05)
    assert len(garment.seams) == len(pattern.seams)
    assert all(len(s.side_a) == len(s.side_b) > 0 for s in garment.seams)
    # the flat layout is a compact sheet, well inside the garment check's 6 m
    extent = np.ptp(garment.pattern, axis=0)
    assert np.hypot(*extent) < 4.5 and extent.max() < 2.5 * extent.min()
    if path.parent.name in LONG_LAYOUT:
        side_by_side = sum(np.ptp(info.local_pattern(garment, p.name)[:, 0]) for p in pattern.panels)
        assert side_by_side > 5.5


def test_the_corpus_has_right_wrong_stitches_darts_and_mirrored_circle_skirts():
    specs = {p.parent.name: json.loads(p.read_text()) for p in SPECS}
    right_wrong = [n for n, s in specs.items() if any(len(st) == 3 for st in s["pattern"]["stitches"])]
    darts = [n for n, s in specs.items() if any(st[0]["panel"] == st[1]["panel"] for st in s["pattern"]["stitches"])]
    # (the shared corpus README says 5 designs: the specs hold 8 right_wrong stitches in 2)
    assert right_wrong == ["rand_s01134", "rand_s01162"] and len(darts) >= 10
    # a circle-skirt back: its four vertices lie on one line (no polygon area), its arcs wind clockwise
    gc = specs["rand_s01001"]["pattern"]["panels"]["skirt_back"]
    v = np.asarray(gc["vertices"], dtype=np.float64)
    assert abs(v[:, 0] @ np.roll(v[:, 1], -1) - v[:, 1] @ np.roll(v[:, 0], -1)) < 1e-6
    result = read_garmentcode(CORPUS / "rand_s01001" / "rand_s01001_specification.json")
    assert "skirt_back" in result.mirrored and "skirt_front" not in result.mirrored


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.parent.name)
def test_corpus_design_is_placed_round_the_body_as_a_valid_garment(path, female_body):
    """Placed round the average female body at 3 cm (what the corpus benchmark sews): a valid
    garment (the placement once squashed a triangle of rand_s01093 to 7e-13 m², which the
    garment refused as degenerate: the benchmark's one crash), clear of the body."""
    from bolt.metrics import body_penetration

    pattern = read_garmentcode(path, body=female_body).pattern
    garment, _ = mesh_pattern(pattern, edge_length=0.03, body=female_body)  # raises on a degenerate one
    assert body_penetration(female_body.vertices, female_body.faces, garment.vertices).count == 0


@pytest.mark.parametrize("design", ["rand_s01001", "rand_s01183"])
def test_circle_skirts_hang_from_their_waist_inside_the_arms(design, female_body):
    """A full circle skirt (two half-annulus panels whose sides are radii) hangs from its waist:
    its side seams run down the body, not level with the waist (wrapped with pattern v as the
    height, the sides stuck out from it as a flat disk through the hands, and the hands then held
    the side seams 6 cm open), and it stays inside the arms and hands that hang beside the hips
    (75 of rand_s01001's 1,692 skirt vertices were out past them, 193 of rand_s01183's 2,332)."""
    from bolt.patterns.placement import body_envelope, hang_centre

    pattern = read_garmentcode(CORPUS / design / f"{design}_specification.json", body=female_body).pattern
    skirts = {p.name for p in pattern.panels if p.label == "skirt"}
    assert skirts == {p.name for p in pattern.panels if hang_centre(p) is not None}  # not the bodice's neckline
    garment, _ = mesh_pattern(pattern, edge_length=0.03, body=female_body)
    names = [p.name for p in garment.panels]
    on_skirt = np.isin(np.asarray(names)[garment.vertex_panel], sorted(skirts))
    x = garment.vertices[on_skirt]
    room = body_envelope(female_body).room(x[:, 1])
    assert (np.abs(x[:, 0]) <= room).all(), f"{(np.abs(x[:, 0]) > room).sum()} skirt vertices out past an arm"
    sides = [s for s in garment.seams if {names[garment.vertex_panel[s.side_a[0]]],
                                          names[garment.vertex_panel[s.side_b[0]]]} == {"skirt_front", "skirt_back"}]
    assert len(sides) == 2
    for seam in sides:
        drawn = float(np.linalg.norm(np.diff(garment.pattern[seam.side_a], axis=0), axis=1).sum())
        drop = np.ptp(garment.vertices[seam.side_a, 1])
        assert drop > 0.8 * drawn, f"a side seam {drawn:.2f} m long drops only {drop:.2f} m"


@pytest.mark.parametrize("design", ["rand_s01051", "rand_s01151"])
def test_godets_are_placed_at_the_slits_they_are_sewn_into(design, female_body):
    """GarmentCode lays a skirt's godets out in a row far from their slits (rand_s01051's six
    front godets span 1.9 m of its layout, the slits 0.4 m); the import moves each insert
    sideways so that it is placed where its slit is, on its host's ellipse: each seam's two sides
    are placed closer than half the side's length (before, 9-29 cm apart on rand_s01051, 13 cm on
    rand_s01151)."""
    result = read_garmentcode(CORPUS / design / f"{design}_specification.json", body=female_body)
    assert any(n.startswith("inserts moved sideways") for n in result.notes)
    garment, _ = mesh_pattern(result.pattern, edge_length=0.03, body=female_body)
    names = [p.name for p in garment.panels]
    godet_seams = [s for s in garment.seams if names[garment.vertex_panel[s.side_a[0]]].startswith("ins_")
                   or names[garment.vertex_panel[s.side_b[0]]].startswith("ins_")]
    assert len(godet_seams) >= 12
    for seam in godet_seams:
        gap = np.linalg.norm(garment.vertices[seam.side_a].mean(axis=0) - garment.vertices[seam.side_b].mean(axis=0))
        side = np.linalg.norm(np.diff(garment.pattern[seam.side_a], axis=0), axis=1).sum()
        assert gap < 0.5 * side, f"{seam.name}: its two {side * 100:.0f} cm sides placed {gap * 100:.0f} cm apart"


def test_tiers_turned_in_their_plane_wrap_the_body_below_their_skirt(male_body):
    """rand_s01003's skirt tiers are GarmentCode panels turned 15° in their own plane (they
    follow the pencil skirt's slanted hem).  They used to be placed as flat strips, as
    GarmentCode laid them out in two planes 46 cm apart, across the shins; the turn now goes into
    the panel's 2D frame, so each tier wraps the body like the skirt it is sewn to (same 3D
    layout, upright frame).  On male-average (on whom the tiers hang above the floor): the
    tiers meet the skirt's hem within 3 cm (were 15-22 cm apart) and each other within 5 cm,
    front and back meet at the sides within 15 cm (were 46 cm; the pencil skirt's own side
    seams are placed 4-7 cm apart, a slanted tier's ends up to 14 cm)."""
    result = read_garmentcode(CORPUS / "rand_s01003" / "rand_s01003_specification.json", body=male_body)
    tiers = [p for p in result.pattern.panels if p.name.startswith(("skirt_front_", "skirt_back_"))]
    assert len(tiers) == 4 and all(p.placement.part == "torso" for p in tiers)
    # the grain turned with the frame: still along GarmentCode's vertical, mirrored for the backs
    assert {round(float(np.degrees(p.grain_angle))) for p in tiers} == {75, 105}
    garment, _ = mesh_pattern(result.pattern, edge_length=0.03, body=male_body)
    names = [p.name for p in garment.panels]
    tier = lambda n: n.startswith(("skirt_front_", "skirt_back_"))
    for seam in garment.seams:
        pa, pb = names[garment.vertex_panel[seam.side_a[0]]], names[garment.vertex_panel[seam.side_b[0]]]
        if not (tier(pa) or tier(pb)):
            continue
        bound = 0.03 if tier(pa) != tier(pb) else 0.05 if pa[:11] == pb[:11] else 0.15
        gap = np.median(np.linalg.norm(garment.vertices[seam.side_a] - garment.vertices[seam.side_b], axis=1))
        assert gap < bound, f"{seam.name} ({pa}-{pb}): sides placed {gap * 100:.0f} cm apart"
    for k, name in enumerate(names):
        if tier(name):
            z = garment.vertices[garment.vertex_panel == k, 2]
            assert np.ptp(z) > 0.05, f"{name} is placed flat (depth {np.ptp(z) * 100:.1f} cm)"


@pytest.mark.parametrize("design", ["rand_s01025", "rand_s01083", "rand_s01153"])
def test_trouser_pieces_are_placed_as_a_tube_round_each_leg(design, male_body):
    """GarmentCode's pants pieces (and their cuffs) go round the leg on their side, as the
    library's trousers do.  They were wrapped round both legs as one, like a skirt: a front and
    a back piece's inseams were then placed 18-27 cm apart, at the front and the back of the
    hips' ellipse, and the sewing closed them through the narrow gap between male-average's
    shins (1-21 self-intersecting pairs left in each of these three at 1.5 cm).  Now, below the
    crotch, the two sides of every seam between two pieces of one leg are wrapped within 4 cm
    of each other (3.6 cm at most today), before the push off the body."""
    from bolt.patterns.placement import PlacementConfig, _leg_frame, body_envelope

    pattern = read_garmentcode(CORPUS / design / f"{design}_specification.json", body=male_body).pattern
    legs = {p.name: p for p in pattern.panels if "pant" in p.name}
    for name, panel in legs.items():  # GarmentCode's l/r is the character's left/right, Bolt's L/R
        assert panel.placement.part == ("leg.L" if "l" in name.split("_") else "leg.R"), name
    env, config = body_envelope(male_body), PlacementConfig()
    below = male_body.landmarks["crotch"][1] - 0.05
    f = np.linspace(0.0, 1.0, 12)[:, None]
    checked = 0
    for seam in pattern.seams:
        a, b = legs.get(seam.a.panel), legs.get(seam.b.panel)
        if a is None or b is None or a is b or a.placement.part != b.placement.part:
            continue
        placed = []
        for side, panel in ((seam.a, a), (seam.b, b)):
            e = panel.edge(side.edge)
            start, end = (e.end, e.start) if side.reverse else (e.start, e.end)
            origin, radial, _ = _leg_frame(panel, start * (1 - f) + end * f, male_body, env, config,
                                           panel.placement.girth_share)
            placed.append(origin + radial)
        low = (placed[0][:, 1] < below) & (placed[1][:, 1] < below)
        if low.sum() < 3:
            continue
        gap = np.linalg.norm(placed[0][low] - placed[1][low], axis=1).max()
        assert gap < 0.04, f"{seam.name} ({a.name}-{b.name}): sides wrapped {gap * 100:.0f} cm apart below the crotch"
        checked += 1
    assert checked >= 4  # inseam and outseam of each leg at least


def test_a_balloon_sleeve_s_underarm_sides_are_wrapped_to_the_same_place(female_body):
    """rand_s01057's sleeves are drawn with a straight overarm side and an underarm side that
    runs round the arm to a narrow wrist (a balloon sleeve: 34 cm across 5 cm from its wrist
    end, 13.6 cm at it).  Each row of a tube is centred on the panel's angle, so the front's and
    the back's underarm sides are wrapped to the same points under the arm.  Wrapped round one
    centre line, the wrist end went past the top of the arm to the back, and the sides were
    placed on either side of the arm (the sewing found the seam held 9 cm open by it)."""
    from bolt.patterns.placement import PlacementConfig, _limb_frame

    pattern = read_garmentcode(CORPUS / "rand_s01057" / "rand_s01057_specification.json", body=female_body).pattern
    f = np.linspace(0.0, 1.0, 9)[:, None]
    for stitch in ("stitch-6", "stitch-26"):  # left and right: the front's e2 to the back's e1
        seam = next(s for s in pattern.seams if s.name == stitch)
        placed = []
        for side in (seam.a, seam.b):
            panel = pattern.panel(side.panel)
            assert panel.placement.part.startswith("arm.") and panel.label == "sleeve"
            e = panel.edge(side.edge)
            start, end = (e.end, e.start) if side.reverse else (e.start, e.end)
            o, r = _limb_frame(panel, start * (1 - f) + end * f, female_body, PlacementConfig(),
                               panel.placement.girth_share)
            placed.append(o + r)
        gap = np.linalg.norm(placed[0] - placed[1], axis=1)
        assert gap.max() < 0.01, f"{stitch}: the underarm sides wrapped up to {gap.max() * 100:.1f} cm apart"


@pytest.mark.parametrize("design", ["rand_s01057", "rand_s01177"])
def test_sleeve_cuffs_are_tubes_at_the_end_of_their_sleeve(design, female_body):
    """A sleeve's cuff (GarmentCode lays it out beyond the sleeve, along its own body's arm) is
    wrapped round the arm and moved along it to meet its sleeve's end.  Left where GarmentCode
    put it, it was a flat pair of panels out past the forearm, 12-17 cm from the sleeve end it
    is sewn to, and rand_s01057's long cuffs were pressed flat through the forearm by the
    sewing (80 body crossings)."""
    result = read_garmentcode(CORPUS / design / f"{design}_specification.json", body=female_body)
    pattern = result.pattern
    assert any(n.startswith("cuffs moved along the arm") for n in result.notes)
    cuffs = [p for p in pattern.panels if p.label == "cuff" and "pant" not in p.name]
    assert len(cuffs) == 4 and all(p.placement.part.startswith("arm.") for p in cuffs)
    for cuff in cuffs:
        seam = next(s for s in pattern.seams if cuff.name in (s.a.panel, s.b.panel)
                    and pattern.panel(s.b.panel if s.a.panel == cuff.name else s.a.panel).label == "sleeve")
        mine, theirs = (seam.a, seam.b) if seam.a.panel == cuff.name else (seam.b, seam.a)
        sleeve = pattern.panel(theirs.panel)
        assert sleeve.placement.part == cuff.placement.part
        # where the sewn edges sit along the arm (distance from the wrist)
        at_cuff = cuff.placement.v0 + cuff.edge(mine.edge).polyline()[:, 1].mean()
        at_sleeve = sleeve.placement.v0 + sleeve.edge(theirs.edge).polyline()[:, 1].mean()
        assert at_cuff == pytest.approx(at_sleeve, abs=1e-6)
    if design == "rand_s01177":  # a loose cuff: placed, its sides meet the sleeve's
        garment, _ = mesh_pattern(pattern, edge_length=0.03, body=female_body)
        names = [p.name for p in garment.panels]
        for seam in garment.seams:
            pa, pb = names[garment.vertex_panel[seam.side_a[0]]], names[garment.vertex_panel[seam.side_b[0]]]
            if {pattern.panel(pa).label, pattern.panel(pb).label} == {"cuff", "sleeve"}:
                gap = np.median(np.linalg.norm(garment.vertices[seam.side_a] - garment.vertices[seam.side_b], axis=1))
                assert gap < 0.06, f"{seam.name} ({pa}-{pb}): sides placed {gap * 100:.0f} cm apart"


def test_a_wrap_grown_inside_the_arms_keeps_its_perimeter():
    from bolt.patterns.placement import _grow_inside_arms, _perimeter

    a, b = np.array([0.2, 0.2, 0.2]), np.array([0.12, 0.12, 0.12])
    scale, room = np.array([2.0, 2.0, 1.2]), np.array([0.3, 0.1, 0.3])
    a2, b2 = _grow_inside_arms(a, b, scale, room)
    np.testing.assert_allclose(_perimeter(a2, b2), _perimeter(a * scale, b * scale), rtol=1e-9)
    # capped at the room (never narrower than the body's own ellipse); wider room: as grown
    np.testing.assert_allclose(a2, [0.3, 0.2, 0.24])
    assert b2[0] > 0.24 and b2[1] > b2[0] and b2[2] == pytest.approx(0.144)
