"""The garment library and placement: every garment drafts, meshes and is placed around four
bodies with no vertex inside the body, no triangle through it and no two panels cutting each
other; sizes follow the body."""

from __future__ import annotations

import numpy as np
import pytest

from bolt.bodies import make_preset
from bolt.metrics import body_penetration, mesh_intersections, self_intersections
from bolt.model import FABRICS, PatternError
from bolt.patterns import (
    GARMENTS,
    PlacementConfig,
    build_pattern,
    garment_names,
    list_garments,
    mesh_pattern,
)

BODIES = ("female-average", "male-average", "child", "obese-2")


@pytest.fixture(scope="module")
def bodies():
    return {name: make_preset(name) for name in BODIES}


def test_the_library_lists_its_garments_with_descriptions():
    names = garment_names()
    assert names == ["t-shirt", "shirt", "trousers", "skirt", "dress", "jacket", "hi-vis-vest"]
    listed = dict(list_garments())
    assert set(listed) == set(names) and all(len(d) > 10 for d in listed.values())
    for g in GARMENTS.values():
        assert g.fabric in FABRICS


@pytest.mark.parametrize("body_name", BODIES)
def test_every_garment_is_placed_clear_of_the_body(bodies, body_name):
    body = bodies[body_name]
    for name in garment_names():
        pattern = build_pattern(name, body)
        assert pattern.layer == GARMENTS[name].layer and pattern.fabric.name == GARMENTS[name].fabric
        garment, _ = mesh_pattern(pattern, edge_length=0.025, body=body)
        pen = body_penetration(body.vertices, body.faces, garment.vertices)
        assert pen.count == 0, f"{name} on {body_name}: {pen.count} vertices inside the body"
        hits = mesh_intersections(garment.vertices, garment.triangles, body.vertices, body.faces)
        assert len(hits) == 0, f"{name} on {body_name}: {len(hits)} triangles cut the body"
        # panels are laid over each other where their wraps meet: sewing starts untangled
        crossed = self_intersections(garment.vertices, garment.triangles, vertex_group=garment.seam_group_of,
                                     sewn=False)
        assert len(crossed) == 0, f"{name} on {body_name}: {len(crossed)} triangle pairs of the garment cross"
        # seams start open but bounded: each side faces its partner across the body at most
        for seam in garment.seams:
            gap = np.linalg.norm(garment.vertices[seam.side_a] - garment.vertices[seam.side_b], axis=1)
            assert gap.max() < 0.6, f"{name} {seam.name}: sides {gap.max():.2f} m apart"


@pytest.mark.parametrize(("body_name", "name"), [("female-average", "jacket"), ("obese-2", "t-shirt")])
def test_sleeves_are_laid_over_the_torso_panels_at_the_armpit(bodies, body_name, name):
    """At the sewing resolution the wrapped sleeves and torso panels used to cross at the
    armpits (68 and 94 pairs); placement lays the sleeves over them, keeping the body clear,
    the panels' shape and the seams' sides facing each other."""
    body = bodies[body_name]
    garment, info = mesh_pattern(build_pattern(name, body), edge_length=0.015, body=body)
    assert len(self_intersections(garment.vertices, garment.triangles, vertex_group=garment.seam_group_of,
                                  sewn=False)) == 0
    assert body_penetration(body.vertices, body.faces, garment.vertices).count == 0
    # laying a panel over another shifts it, it does not crumple it: all but a handful of
    # edges (at the underarm, where the sleeve is moved off the torso panel's side) keep at
    # least half their pattern length, and none collapses
    edges = garment.topology[0]
    ratio = (np.linalg.norm(np.diff(garment.vertices[edges], axis=1)[:, 0], axis=1)
             / np.linalg.norm(np.diff(garment.pattern[edges], axis=1)[:, 0], axis=1))
    assert ratio.min() > 0.05 and (ratio < 0.5).mean() < 0.005
    for seam in garment.seams:
        gap = np.linalg.norm(garment.vertices[seam.side_a] - garment.vertices[seam.side_b], axis=1)
        assert gap.max() < 0.35, f"{name} {seam.name}: sides {gap.max():.2f} m apart"


def test_front_panels_are_in_front_and_sleeves_on_their_arms(female_body):
    body = female_body
    garment, _ = mesh_pattern(build_pattern("shirt", body), edge_length=0.03, body=body)
    names = [p.name for p in garment.panels]
    centre = {n: garment.vertices[garment.vertex_panel == i].mean(0) for i, n in enumerate(names)}
    assert centre["front"][2] > body.landmarks["chest"][2] + 0.05 > centre["back"][2] + 0.1
    for side, sign in (("L", 1), ("R", -1)):
        for face in ("front", "back"):
            c = centre[f"sleeve-{face}.{side}"]
            elbow = body.landmarks[f"elbow.{side}"]
            assert sign * c[0] > 0.2 and np.linalg.norm(c - elbow) < 0.25
        assert np.linalg.norm(centre[f"cuff.{side}"] - body.landmarks[f"wrist.{side}"]) < 0.12
    assert abs(centre["collar"][1] - body.landmarks["neck"][1]) < 0.1


def test_placement_is_a_few_centimetres_outside_the_skin(female_body):
    import igl

    body = female_body
    garment, _ = mesh_pattern(build_pattern("t-shirt", body), edge_length=0.03, body=body)
    front = garment.vertices[garment.vertex_panel == 0]
    d = np.abs(igl.signed_distance(front, body.vertices, body.faces)[0])
    assert 0.015 < np.median(d) < 0.08


def test_sizes_follow_the_body(bodies):
    for body in bodies.values():
        m = body.measurements
        tee = build_pattern("t-shirt", body)
        chest = 2 * sum(tee.panel(p).edge("hem").length for p in ("front", "back")) / 2
        width = lambda pat, panel, v: float(np.ptp(_chord(pat.panel(panel), v)))
        v_chest = tee.panel("front").edge("side.L").end[1] - 0.01
        assert 2 * width(tee, "front", v_chest) + 2 * width(tee, "back", v_chest) > m["bust"]
        assert chest >= m["hips"] or chest >= m["bust"]
        jacket, shirt = build_pattern("jacket", body), build_pattern("shirt", body)
        assert width(jacket, "front", v_chest * 0.5) > width(shirt, "front", v_chest * 0.5)
        trousers = build_pattern("trousers", body)
        hip = sum(trousers.panel(p).edge("hip").start[0] - trousers.panel(p).edge("rise").end[0]
                  for p in ("front.L", "back.R"))
        assert 2 * hip > m["hips"]
        skirt = build_pattern("skirt", body)
        assert 2 * skirt.panel("front").edge("hem").length > m["hips"]
        # the sleeve cap is drafted to the armhole's length exactly
        for s in ("L", "R"):
            cap = shirt.panel(f"sleeve-front.{s}").edge("cap").length
            assert cap == pytest.approx(shirt.panel("front").edge(f"armhole.{s}").length, rel=1e-9)
    small, big = build_pattern("t-shirt", bodies["child"]), build_pattern("t-shirt", bodies["obese-2"])
    assert small.panel("front").area < 0.5 * big.panel("front").area


def _chord(panel, v):
    from bolt.patterns.placement import _width_profile

    lo, hi = _width_profile(panel, np.array([v]))
    return np.array([lo[0], hi[0]])


def test_the_vest_has_straps_and_pockets_sewn_onto_its_faces(female_body):
    pattern = build_pattern("hi-vis-vest", female_body)
    labels = [p.label for p in pattern.panels]
    assert labels.count("strap") == 4 and labels.count("pocket") == 2
    garment, info = mesh_pattern(pattern, edge_length=0.02, body=female_body)
    names = [p.name for p in garment.panels]
    attached = [s for s in garment.seams if "strap" in s.name or "pocket" in s.name]
    assert len(attached) == 10
    assert [garment.seams[i] for i in info.attachment_seams] == attached
    for seam in attached:
        host = names[garment.vertex_panel[seam.side_b[0]]]
        assert host in ("front", "back")
        offset = garment.vertices[seam.side_a] - garment.vertices[seam.side_b]
        # sewn on with a seam offset: the piece sits attach_offset outside its host, outward
        gap = np.linalg.norm(offset, axis=1)
        assert np.allclose(gap, PlacementConfig().attach_offset, atol=3e-4)
        radial = garment.vertices[seam.side_b] * (1, 0, 1)  # away from the vertical body axis
        assert ((offset * radial).sum(axis=1) > 0).all()


def test_unknown_garments_and_options_are_rejected(female_body):
    with pytest.raises(PatternError, match="unknown garment"):
        build_pattern("kilt", female_body)
    with pytest.raises(PatternError, match="unknown option"):
        build_pattern("t-shirt", female_body, colour=3)
    with pytest.raises(PatternError, match="not a number"):
        build_pattern("t-shirt", female_body, ease="loose")
    longer = build_pattern("t-shirt", female_body, length=0.1)
    base = build_pattern("t-shirt", female_body)
    rise = lambda p: p.panel("front").edge("side.L").end[1] - p.panel("front").edge("side.L").start[1]
    assert rise(longer) == pytest.approx(rise(base) + 0.1)


def test_a_body_without_measurements_or_landmarks_is_rejected(female_body):
    from bolt.model import Body

    # a 1 m box: a valid closed body, but not measured and without landmarks
    v = np.array([(x, y, z) for x in (-0.2, 0.2) for y in (0.0, 1.0) for z in (-0.1, 0.1)])
    f = np.array([(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6),
                  (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)])
    with pytest.raises(PatternError, match="no landmark 'hips'"):
        build_pattern("t-shirt", Body(vertices=v, faces=f, name="box"))
    with pytest.raises(PatternError, match="no measurement 'bust'"):
        build_pattern("t-shirt", Body(vertices=v, faces=f, landmarks=female_body.landmarks))
    pattern = build_pattern("skirt", female_body)
    with pytest.raises(PatternError, match="no landmark 'crotch'"):
        mesh_pattern(pattern, edge_length=0.05, body=Body(vertices=v, faces=f, name="box"))


def test_placement_is_deterministic(female_body):
    pattern = build_pattern("trousers", female_body)
    a, _ = mesh_pattern(pattern, edge_length=0.04, body=female_body)
    b, _ = mesh_pattern(pattern, edge_length=0.04, body=female_body)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.triangles, b.triangles)
