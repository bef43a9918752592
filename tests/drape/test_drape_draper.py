"""The progressive draper (Algorithm 1): layer order, frozen lower layers as colliders."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh
from tests.conftest import tube_garment

from bolt.drape import ClothConfig, CollisionField, FieldConfig
from bolt.drape.draper import DrapeConfig, drape, drift, layer_order
from bolt.metrics import mesh_intersections
from bolt.model import BoltInputError


def horizontal(g, y_axis=0.5):
    """The tube fixture (axis +Y) turned to lie along X at height ``y_axis``."""
    v = g.vertices.copy()
    y_mid = 0.5 * (v[:, 1].min() + v[:, 1].max())
    out = np.stack([v[:, 1] - y_mid, -v[:, 0] + y_axis, v[:, 2]], axis=1)
    return g.with_vertices(out)


@pytest.fixture(scope="module")
def bar():
    b = trimesh.creation.cylinder(radius=0.07, height=0.8, sections=48)
    b.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    b.apply_translation([0, 0.5, 0])
    return SimpleNamespace(vertices=np.asarray(b.vertices), faces=np.asarray(b.faces))


def test_two_layers_started_interpenetrating_end_ordered(bar):
    """The outer garment starts 3 cm low, its upper half inside the inner garment (which is
    wound inwards, so the collider must turn it out first); draped after it, it is pushed out of
    the inner garment's sealed volume and rests over it with no intersection."""
    inner = horizontal(tube_garment(radius=0.085, height=0.3, nu=25, nv=13, name="inner", layer=0))
    outer = horizontal(tube_garment(radius=0.095, height=0.26, nu=29, nv=12, name="outer", layer=1), y_axis=0.47)
    assert len(mesh_intersections(inner.vertices, inner.triangles, outer.vertices, outer.triangles)) > 0
    cfg = DrapeConfig(cloth=ClothConfig(max_steps=150), floor=False)  # a bar in the air: no ground under it
    result = drape(bar, [outer, inner], cfg)
    assert [g.name for g in result.garments] == ["inner", "outer"]
    g_in, g_out = result.garments
    inner_field = CollisionField([(g_in.vertices, g_in.triangles)], FieldConfig(eps_sdf=0.0))
    assert inner_field.query(g_out.vertices)[0].min() > 0.0  # the outer layer is outside the inner
    assert len(mesh_intersections(g_in.vertices, g_in.triangles, g_out.vertices, g_out.triangles)) == 0
    rep = result.report()["garments"]
    assert rep[1]["lower_layer_intersections"] == {"inner": 0}
    for r in rep:
        assert r["penetration"]["count"] == 0
        assert r["self_intersections"] == 0
        assert r["seam_gap_max_m"] < 1e-3
        assert r["simulation"]["settled"]
        assert r["drift"]["drift_steps"] == 30  # measured; bounded for one layer below
    for g in result.garments:
        assert np.isfinite(g.vertices).all()


def test_a_drape_ends_at_rest(bar):
    """A tube hung on a bar: "settled" (few vertices moving more than 3 mm a step) stops while it
    still slides round the bar, p99 26 mm in the drift check's 1 s; the rest phase that ends the
    drape steps on until it is at rest, and then the check moves it p99 0.2 mm (bound 1 mm, as
    #16 asks of every drape)."""
    tube = horizontal(tube_garment(radius=0.085, height=0.3, nu=25, nv=13, name="tube", layer=0))
    cloth = ClothConfig(max_steps=150)
    at_rest = drape(bar, [tube], DrapeConfig(cloth=cloth, floor=False)).report()["garments"][0]
    assert at_rest["simulation"]["at_rest"] and at_rest["simulation"]["rest_steps"] > 0
    assert at_rest["drift"]["drift_p99_mm"] <= 1.0, at_rest["drift"]
    settled = drape(bar, [tube], DrapeConfig(cloth=dataclasses.replace(cloth, rest_steps=0),
                                            floor=False)).report()["garments"][0]
    assert settled["simulation"]["settled"] and settled["simulation"]["at_rest"] is None
    assert settled["drift"]["drift_p99_mm"] > 5.0, settled["drift"]


def test_the_drift_check_sees_a_sheet_at_rest_still_and_a_falling_one_move():
    """A flat sheet settled on a table moves 0 mm in the check's 1 s; the same sheet let go 5 cm
    above it falls (48 mm)."""
    from tests.conftest import grid_panel

    from bolt.drape import ClothSolver
    from bolt.drape.solver import contact_clearance
    from bolt.model import FABRICS, Garment, Panel

    table = trimesh.creation.box(extents=[1.0, 0.2, 1.0])
    table.apply_translation([0.0, -0.1, 0.0])  # its top at y = 0
    uv, tris, _ = grid_panel(0.4, 0.4, 17, 17)
    sheet = Garment(name="sheet", vertices=np.stack([uv[:, 0] - 0.2, np.zeros(len(uv)), 0.2 - uv[:, 1]], axis=1),
                    pattern=uv, triangles=tris, triangle_panel=np.zeros(len(tris), int),
                    panels=(Panel("p", "body", FABRICS["cotton-jersey"]),))
    cloth = ClothConfig()
    field = CollisionField([(np.asarray(table.vertices), np.asarray(table.faces))])
    start = sheet.vertices + [0.0, float(contact_clearance(sheet, cloth).max()), 0.0]
    rest = ClothSolver(sheet.with_vertices(start), field, cloth).run(max_steps=60).positions
    still = drift(sheet.with_vertices(rest), field, cloth, 30)
    assert still["drift_p99_mm"] <= 0.1 and still["drift_s"] == 1.0, still
    falling = drift(sheet.with_vertices(rest + [0.0, 0.05, 0.0]), field, cloth, 30)
    assert falling["drift_median_mm"] > 30.0, falling


def test_layer_order_is_stable_and_names_are_unique():
    a = tube_garment(name="a", layer=1)
    b = tube_garment(name="b", layer=0)
    c = tube_garment(name="c", layer=1)
    assert [g.name for g in layer_order([a, b, c])] == ["b", "a", "c"]
    with pytest.raises(BoltInputError, match="named 'a'"):
        layer_order([a, dataclasses.replace(b, name="a")])


def test_two_tubes_on_a_body_end_ordered(female_body):
    """On an Anny body: a tight inner tube and a looser, shorter outer one that starts inside it."""
    from tests.conftest import torso_tube

    inner = torso_tube(female_body, nu=48, nv=12, offset=0.012, name="inner", layer=0)
    outer = torso_tube(female_body, nu=52, nv=10, offset=0.008, squeeze=1.04, name="outer", layer=1,
                       above_hip=0.04, below_chest=0.09)
    result = drape(female_body, [inner, outer], DrapeConfig(cloth=ClothConfig(max_steps=120)))
    g_in, g_out = result.garments
    for r in result.report()["garments"]:
        assert r["penetration"]["count"] == 0, r
        assert r["body_intersections"] == 0  # the body's vertices and edges are obstacles too
        assert r["self_intersections"] == 0
        assert r["simulation"]["settled"]
    # every outer vertex ends outside the inner garment (the paper's vertex-against-field
    # guarantee), and no triangle of one crosses the other: where the inner's vertices poked
    # between the outer's, the untangling took the outer back out before it settled again (44
    # pairs crossed before it, measured with DrapeConfig(untangle=UntangleConfig(rounds=0)))
    pairs = mesh_intersections(g_in.vertices, g_in.triangles, g_out.vertices, g_out.triangles)
    assert len(pairs) == 0
    assert result.report()["garments"][1]["lower_layer_intersections"] == {"inner": 0}
    inner_field = CollisionField([(g_in.vertices, g_in.triangles)], FieldConfig(eps_sdf=0.0))
    body_field = CollisionField([(female_body.vertices, female_body.faces)])
    from bolt.drape.field import outward_faces

    faces = outward_faces(g_in.vertices, g_in.triangles, g_in.triangle_panel, body_field)
    inner_field = CollisionField([(g_in.vertices, faces)], FieldConfig(eps_sdf=0.0))
    assert inner_field.query(g_out.vertices)[0].min() > 0.0


def test_restored_pieces_cut_by_their_host_go_back_on_top_of_it():
    """A pocket restored half under its host (a tube around a cylinder body): the pieces' pass
    moves the pocket alone, out of the host's field and on until nothing crosses; the host stays
    put."""
    from tests.conftest import grid_panel

    from bolt.drape.draper import _untangle_pieces
    from bolt.model import FABRICS, Garment, Panel

    tube = tube_garment(radius=0.15, height=0.4, nu=25, nv=17)
    uv, tris, _ = grid_panel(0.08, 0.08, 6, 6)
    theta = np.pi / 2 + (uv[:, 0] - 0.04) / 0.15
    y = 1.06 + uv[:, 1]
    radius = np.where(y < 1.1, 0.145, 0.156)  # the lower half inside the tube
    pocket = np.stack([radius * np.cos(theta), y, radius * np.sin(theta)], axis=1)
    n = tube.vertex_count
    garment = Garment(
        name="tube-with-pocket", vertices=np.concatenate([tube.vertices, pocket]),
        pattern=np.concatenate([tube.pattern, uv + [1.0, 0.0]]), triangles=np.concatenate([tube.triangles, tris + n]),
        triangle_panel=np.concatenate([tube.triangle_panel, np.full(len(tris), 2)]),
        panels=tube.panels + (Panel("pocket", "pocket", FABRICS["polyester"]),), seams=tube.seams,
    )
    host_tris = garment.triangles[garment.triangle_panel < 2]
    pocket_tris = garment.triangles[garment.triangle_panel == 2]
    before = mesh_intersections(garment.vertices, pocket_tris, garment.vertices, host_tris)
    assert len(before) > 5
    body = trimesh.creation.cylinder(radius=0.08, height=0.6)
    body.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0)))
    body.apply_translation((0, 1.1, 0))
    field = CollisionField([(body.vertices, body.faces)])
    out, summary = _untangle_pieces(garment, field, field, [], DrapeConfig(), None)
    x = out.vertices
    assert summary["pieces"] and summary["pushed_out"] >= 6 and summary["pairs_after"] == 0
    assert len(mesh_intersections(x, pocket_tris, x, host_tris)) == 0
    np.testing.assert_array_equal(x[:n], garment.vertices[:n])  # the host does not move
    # every pocket vertex ends outside the host's cylinder (r = 0.15), on top of it
    assert (np.linalg.norm(x[n:, [0, 2]], axis=1) > 0.15).all()
