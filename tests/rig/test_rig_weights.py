"""Skin-weight transfer by cloth normals (§7): the Fig. 7 armpit, seams, fallback, inpainting, bad input."""

import dataclasses

import numpy as np
import pytest
from tests.conftest import grid_panel, tube_garment
from tests.rig.arm_sleeves import PINCH, arm_frame, arm_sleeve, descendants

from bolt.model import (
    FABRICS,
    BoltInputError,
    Garment,
    Panel,
    SkinWeightError,
    check_skin_weights,
)
from bolt.rig import RigConfig, transfer_weights
from bolt.rig.pose import rebind
from bolt.rig.weights import (
    SOURCE_CLOSEST,
    SOURCE_INPAINTED,
    SOURCE_NORMAL,
    GarmentGraph,
    _inpaint,
)


@pytest.fixture(scope="module")
def pinched(female_body):
    return rebind(female_body, PINCH)


@pytest.fixture(scope="module")
def layers(pinched):
    """Two sleeves around the left upper arm, 1 cm and 2 cm from the skin (Fig. 7's two layers)."""
    return (arm_sleeve(pinched, 0.01, start=0.3, end=0.9, name="inner"),
            arm_sleeve(pinched, 0.02, start=0.3, end=0.9, name="outer", layer=1))


def armpit_vertices(body, garment) -> np.ndarray:
    """Sleeve vertices on the torso side of the arm, in the upper half of the sleeve."""
    a, axis, length, _, _ = arm_frame(body)
    toward_torso = np.array([-1.0, 0, 0]) + axis[0] * axis  # -X made perpendicular to the arm
    toward_torso /= np.linalg.norm(toward_torso)
    rel = garment.vertices - a
    radial = rel - np.outer(rel @ axis, axis)
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    return (radial @ toward_torso > 0.7) & (rel @ axis < 0.5 * length)


def arm_weight(body, result) -> np.ndarray:
    return result.dense(body.skeleton.joint_count)[:, descendants(body.skeleton, "upperarm01.L")].sum(axis=1)


def test_fig7_armpit_normals_give_the_inner_layer_the_arm_where_closest_points_give_the_torso(pinched, layers):
    inner, outer = layers
    pit = armpit_vertices(pinched, inner)
    assert pit.sum() >= 30
    # the pinch is real: armpit vertices of the inner layer lie closer to the torso than to the arm's skin
    closest = transfer_weights(inner, pinched, RigConfig(method="closest"))
    normal = transfer_weights(inner, pinched, RigConfig(method="normal"))
    arm_closest, arm_normal = arm_weight(pinched, closest)[pit], arm_weight(pinched, normal)[pit]
    torso_by_closest = int((arm_closest < 0.5).sum())
    torso_by_normal = int((arm_normal < 0.5).sum())
    print(f"inner armpit vertices {pit.sum()}: torso-dominated by closest point {torso_by_closest}, "
          f"by normal {torso_by_normal}; arm weight mean {arm_closest.mean():.3f} vs {arm_normal.mean():.3f}")
    assert torso_by_closest >= 10          # measured 18 of 45
    assert torso_by_normal == 0
    assert arm_normal.min() > 0.85          # measured 0.92
    assert normal.normal_count == inner.vertex_count and normal.fallback_count == 0
    assert closest.fallback_count == inner.vertex_count  # the closest-point method counts as fallback everywhere
    # the outer layer is worse off with closest points, and fine with normals
    pit_out = armpit_vertices(pinched, outer)
    arm_out_closest = arm_weight(pinched, transfer_weights(outer, pinched, RigConfig(method="closest")))[pit_out]
    arm_out_normal = arm_weight(pinched, transfer_weights(outer, pinched))[pit_out]
    assert (arm_out_closest < 0.5).sum() > torso_by_closest
    assert arm_out_normal.min() > 0.85


@pytest.mark.parametrize("influences", [4, 8])
def test_weights_are_valid_sorted_and_limited(pinched, layers, influences):
    r = transfer_weights(layers[0], pinched, RigConfig(max_influences=influences))
    assert r.joints.shape == r.weights.shape == (layers[0].vertex_count, influences)
    check_skin_weights(r.joints, r.weights, vertex_count=layers[0].vertex_count, joint_count=pinched.skeleton.joint_count)
    assert (np.diff(r.weights, axis=1) <= 1e-12).all()
    assert (r.weights > 0).sum(axis=1).max() <= influences


def test_sewn_vertices_get_identical_weights(female_body):
    # a two-panel tube around the torso, sewn on both sides
    g = tube_garment(radius=0.19, height=0.3, nu=17, nv=9, y0=1.0)
    r = transfer_weights(g, female_body)
    pairs = g.seam_pairs
    assert len(pairs) == 18
    assert np.array_equal(r.joints[pairs[:, 0]], r.joints[pairs[:, 1]])
    assert np.array_equal(r.weights[pairs[:, 0]], r.weights[pairs[:, 1]])
    # and the torso tube is carried by spine joints
    spine = [female_body.skeleton.index(n) for n in ("spine01", "spine02", "spine03", "spine04", "spine05")]
    dense = r.dense(female_body.skeleton.joint_count)
    assert dense[:, spine].sum(axis=1).mean() > 0.5


def test_normal_search_that_reaches_nothing_falls_back_to_the_closest_point(pinched, layers):
    inner = layers[0]
    short = transfer_weights(inner, pinched, RigConfig(search_distance=0.001))  # the skin is 1 cm away
    closest = transfer_weights(inner, pinched, RigConfig(method="closest"))
    assert short.fallback_count == inner.vertex_count and short.normal_count == 0
    assert (short.source == SOURCE_CLOSEST).all()
    assert np.array_equal(short.joints, closest.joints)
    assert np.allclose(short.weights, closest.weights)
    # fallback distances are the distances to the skin, ~1 cm
    assert np.abs(np.median(short.distance) - 0.01) < 0.002


def test_inward_facing_garment_is_reoriented_and_gets_the_same_weights(pinched, layers):
    inner = layers[0]
    flipped = dataclasses.replace(inner, triangles=inner.triangles[:, ::-1].copy())
    a = transfer_weights(inner, pinched)
    b = transfer_weights(flipped, pinched)
    assert a.flipped_components == 0 and b.flipped_components == 1
    assert np.array_equal(a.joints, b.joints) and np.allclose(a.weights, b.weights, atol=1e-6)


def test_normal_hits_land_on_the_skin_along_the_normal(pinched, layers):
    r = transfer_weights(layers[1], pinched)
    matched = r.source == SOURCE_NORMAL
    # each sleeve vertex is 2 cm out from the skin along its radial ray; the smoothed normal is close to it
    assert np.median(r.distance[matched]) == pytest.approx(0.02, abs=0.003)


def _strip():
    uv, tris, _ = grid_panel(0.4, 0.1, 9, 3)
    verts = np.c_[uv[:, 0], 1.0 + uv[:, 1], np.full(len(uv), 0.3)]
    return Garment(name="strip", vertices=verts, pattern=uv, triangles=tris, triangle_panel=np.zeros(len(tris), int),
                   panels=(Panel("p", "body", FABRICS["polyester"]),))


def test_inpainted_weights_are_harmonic_between_the_matched_ones():
    g = _strip()
    graph = GarmentGraph.of(g)
    x = g.vertices[:, 0]
    known = (x < 0.01) | (x > 0.39)
    values = np.zeros((graph.node_count, 2))
    values[known, 0] = (x[known] > 0.2)
    values[known, 1] = 1 - values[known, 0]
    out, solved = _inpaint(values, known, graph)
    assert np.array_equal(solved, ~known)
    adj = graph.adjacency
    mean = (adj @ out) / np.asarray(adj.sum(axis=1))
    assert np.abs(out[solved] - mean[solved]).max() < 1e-12     # discrete harmonic: each value the mean of its neighbours
    assert out.min() >= 0 and out.max() <= 1 and np.allclose(out.sum(axis=1), 1)
    assert (np.diff(out[np.argsort(x), 0][::3]) >= -1e-12).all()  # monotone from the left end to the right end


def test_inpainting_replaces_the_fallback_of_unmatched_vertices(pinched, layers):
    # a search distance just under the 2 cm gap: part of the layer is matched along its normals, part not
    outer = layers[1]
    r = transfer_weights(outer, pinched, RigConfig(search_distance=0.0199, inpaint=True))
    print(r.summary())
    assert r.inpainted_count > 0 and r.normal_count > 0 and r.fallback_count == 0
    assert (r.source[r.source != SOURCE_NORMAL] == SOURCE_INPAINTED).all()
    check_skin_weights(r.joints, r.weights, vertex_count=outer.vertex_count, joint_count=pinched.skeleton.joint_count)


def test_unrigged_body_is_rejected(female_body, layers):
    bare = dataclasses.replace(female_body, skeleton=None, skin_joints=None, skin_weights=None)
    with pytest.raises(SkinWeightError, match="no rig"):
        transfer_weights(layers[0], bare)


def test_garment_far_from_the_body_is_rejected(pinched, layers):
    far = layers[0].with_vertices(layers[0].vertices + [1.0, 0.0, 0.0])  # draped on some other body
    with pytest.raises(BoltInputError, match="more than 0.5 m from the body") as err:
        transfer_weights(far, pinched)
    assert "garment 'inner' vertex" in str(err.value) and "Fix:" in str(err.value)


def test_non_garment_is_rejected(pinched):
    with pytest.raises(BoltInputError, match="expected a Garment"):
        transfer_weights(pinched, pinched)


@pytest.mark.parametrize("change", [
    {"method": "nearest"}, {"max_influences": 5}, {"search_distance": 0.0}, {"search_distance": float("nan")},
    {"max_body_distance": -1.0}, {"normal_smoothing_iterations": -1}, {"weight_smoothing_iterations": 1.5},
    {"smoothing_alpha": 0.0}, {"smoothing_alpha": 1.5},
])
def test_bad_config_is_rejected(change):
    with pytest.raises(BoltInputError, match="RigConfig") as err:
        RigConfig(**change)
    assert "Fix:" in str(err.value)


def _roughness(garment, result, joint_count):
    d = result.dense(joint_count)
    e = garment.topology[0]
    return float(((d[e[:, 0]] - d[e[:, 1]]) ** 2).sum())


def test_inpainting_smooths_a_loose_skirt_where_the_normal_search_misses(female_body):
    # normals at the skirt's front and back pass between the legs: there the fallback picks one leg or
    # the other (a hard edge), inpainting blends across
    skirt = tube_garment(radius=0.2, height=0.3, nu=31, nv=13, y0=0.45, name="skirt")
    fallback = transfer_weights(skirt, female_body)
    inpainted = transfer_weights(skirt, female_body, RigConfig(inpaint=True))
    assert fallback.fallback_count > 0.2 * skirt.vertex_count and fallback.normal_count > 0.2 * skirt.vertex_count
    assert inpainted.inpainted_count == fallback.fallback_count and inpainted.fallback_count == 0
    J = female_body.skeleton.joint_count
    rough_fallback, rough_inpaint = _roughness(skirt, fallback, J), _roughness(skirt, inpainted, J)
    print(f"weight roughness over skirt edges: fallback {rough_fallback:.2f}, inpainted {rough_inpaint:.2f}")
    assert rough_inpaint < 0.5 * rough_fallback
