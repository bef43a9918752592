"""Quality gates: openings found from the seams, their place relative to the landmarks, and
the bounds that judge a garment's drape metrics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.conftest import tube_garment

from bolt.metrics.gates import QualityGates, check_gates, hanging_opening_shift, opening_shifts, openings
from bolt.model import Body, BoltInputError


def _leg_body(scale: float = 1.0) -> Body:
    """A box standing in for a leg: only its landmarks matter here (knee above the ankle)."""
    import trimesh

    box = trimesh.creation.box(extents=(0.2, 1.0, 0.2))
    v = (np.asarray(box.vertices) + [0.0, 0.5, 0.0]) * scale
    lm = {"ankle.L": np.array([0.0, 0.1, 0.0]) * scale, "knee.L": np.array([0.0, 0.5, 0.0]) * scale,
          "hip.L": np.array([0.0, 0.9, 0.0]) * scale}
    return Body(name=f"leg-{scale}", vertices=v, faces=np.asarray(box.faces), landmarks=lm)


def test_a_tube_sewn_along_its_sides_has_its_two_rims_as_openings():
    tube = tube_garment(nu=13, nv=9)
    loops = openings(tube)
    assert len(loops) == 2
    heights = sorted(float(tube.vertices[loop, 1].mean()) for loop in loops)
    assert heights == pytest.approx([0.9, 1.3])
    # each rim runs over both panels: 13 + 13 vertices, the two seam ends counted on both sides
    assert sorted(len(loop) for loop in loops) == [26, 26]


def test_an_opening_where_the_source_had_it_does_not_shift():
    tube = tube_garment(y0=0.12, height=0.3)
    body = _leg_body()
    shifts = opening_shifts(tube, body, tube, body)
    # both rims lie on the shin: anchored to the ankle → knee segment at 5 % and 80 % of it
    assert [(s["landmark"], s["towards"]) for s in shifts] == [("ankle.L", "knee.L")] * 2
    assert sorted(s["fraction"] for s in shifts) == pytest.approx([0.05, 0.8])
    assert all(s["shift_m"] < 1e-9 for s in shifts)


def test_a_hem_that_rides_up_shifts_by_how_far_it_moved_along_the_leg():
    tube = tube_garment(y0=0.12, height=0.3)
    body = _leg_body()
    up = tube.with_vertices(tube.vertices + [0.0, 0.05, 0.0])
    shifts = opening_shifts(tube, body, up, body)
    assert [s["shift_m"] for s in shifts] == pytest.approx([0.05, 0.05], abs=1e-9)


def test_a_garment_is_judged_by_the_opening_it_hangs_from_not_its_hem():
    """A skirt whose hem dropped 4 cm as it draped but whose waist stayed has not slid; one whose
    waist dropped 2 cm has, by 2 cm; one whose waist rose 4 cm (settling over the body's curves)
    has not slid either.  Without landmarks nothing is judged."""
    tube = tube_garment(y0=0.12, height=0.3)
    body = _leg_body()
    hem = tube.vertices[:, 1] < 0.2
    draped = tube.with_vertices(tube.vertices - np.where(hem[:, None], [0.0, 0.04, 0.0], 0.0))
    (top,) = hanging_opening_shift(tube, draped, body)
    assert top["height_m"] == pytest.approx(0.42) and top["shift_m"] < 1e-9
    slid = tube.with_vertices(tube.vertices - [0.0, 0.02, 0.0])
    assert hanging_opening_shift(tube, slid, body)[0]["shift_m"] == pytest.approx(0.02, abs=1e-9)
    (risen,) = hanging_opening_shift(tube, tube.with_vertices(tube.vertices + [0.0, 0.04, 0.0]), body)
    assert risen["shift_m"] == 0.0 and risen["moved_m"] == pytest.approx(0.04, abs=1e-9)
    bare = dataclasses.replace(body, landmarks={})
    assert hanging_opening_shift(tube, slid, bare) == []


def test_on_a_larger_body_the_opening_is_expected_in_proportion_to_the_segment():
    """The same garment scaled with the body: every opening keeps its place (shift 0); left at
    the small body's size, the hem ends above the big body's ankle by the missing length."""
    tube = tube_garment(y0=0.12, height=0.3)
    small, big = _leg_body(1.0), _leg_body(1.2)
    scaled = tube.with_vertices(tube.vertices * 1.2)
    assert all(s["shift_m"] < 1e-9 for s in opening_shifts(tube, small, scaled, big))
    # unscaled: the hem near the ankle sits at y=0.12 instead of 0.144 → 2.4 cm
    hem = min(opening_shifts(tube, small, tube, big), key=lambda s: s["fraction"])
    assert hem["landmark"] == "ankle.L" and hem["shift_m"] == pytest.approx(0.024, abs=1e-6)


def _metrics(**changes):
    base = {"penetration": {"count": 0}, "body_intersections": 0, "self_intersections": 0, "on_floor": 0,
            "lower_layer_intersections": {"t-shirt": 0}, "seam_gap_max_m": 0.0004,
            "strain": {"stretch_max_p95": 1.03}, "simulation": {"settled": True}}
    for key, value in changes.items():
        base[key] = value
    return base


def test_a_clean_garment_passes_every_gate():
    assert check_gates(_metrics(), QualityGates(), garment="vest", source_stretch=1.05) == []


def test_stretch_is_judged_against_the_source_garments_own():
    """The refit promises the source's strain: 1.30 at p95 passes for a source that had 1.20,
    fails for a source that had 0.90; without the source's stretch it is not judged."""
    m = _metrics(strain={"stretch_max_p95": 1.30})
    assert check_gates(m, QualityGates(), garment="g", source_stretch=1.20) == []
    fails = check_gates(m, QualityGates(), garment="g", source_stretch=0.90)
    assert [f.gate for f in fails] == ["stretch_excess"] and fails[0].value == pytest.approx(0.40)
    assert check_gates(m, QualityGates(), garment="g") == []


@pytest.mark.parametrize(("changes", "gate"), [
    ({"penetration": {"count": 3}}, "inside_body"),
    ({"body_intersections": 1}, "body_crossings"),
    ({"self_intersections": 2}, "self_intersections"),
    ({"on_floor": 5}, "on_floor"),
    ({"lower_layer_intersections": {"t-shirt": 0, "trousers": 11}}, "layer_crossings"),
    ({"seam_gap_max_m": 0.0015}, "seam_gap"),
    ({"strain": {"stretch_max_p95": 1.45}}, "stretch_excess"),
])
def test_each_broken_bound_is_named_with_its_value(changes, gate):
    fails = check_gates(_metrics(**changes), QualityGates(), garment="vest", source_stretch=1.05)
    assert [f.gate for f in fails] == [gate]
    assert str(fails[0]).startswith(f"vest: {gate} ")
    if gate == "layer_crossings":
        assert "'trousers'" in str(fails[0]) and fails[0].value == 11


def test_an_opening_far_from_its_place_fails_and_disabled_gates_judge_nothing():
    shifts = [{"landmark": "ankle.L", "towards": "knee.L", "fraction": 0.07, "vertices": 26, "shift_m": 0.06}]
    fails = check_gates(_metrics(), QualityGates(), garment="trousers", shifts=shifts)
    assert [f.gate for f in fails] == ["opening_shift"] and "ankle.L" in str(fails[0])
    off = dataclasses.replace(QualityGates(), enabled=False)
    assert check_gates(_metrics(self_intersections=40), off, garment="trousers", shifts=shifts) == []


def test_unsettled_fails_only_when_asked():
    m = _metrics(simulation={"settled": False})
    assert check_gates(m, QualityGates(), garment="g") == []
    assert [f.gate for f in check_gates(m, QualityGates(require_settled=True), garment="g")] == ["settled"]


@pytest.mark.parametrize("kwargs", [{"self_intersections": -1}, {"on_floor": -1}, {"seam_gap": -0.001},
                                    {"stretch_excess": -0.1}, {"opening_shift": float("nan")}])
def test_impossible_gates_are_refused(kwargs):
    with pytest.raises(BoltInputError, match="QualityGates"):
        QualityGates(**kwargs)
