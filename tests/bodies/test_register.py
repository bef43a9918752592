"""Registration of bodies of another topology (bolt.bodies.register), checked on bodies made
from Anny itself, where the truth is known: decimated to another vertex count, re-posed, with
holes cut at the eyes and the mouth; and each refusal.  A body with a rig of its own is dressed
in tests/pipeline/test_pipeline_fit.py."""

from __future__ import annotations

import igl
import numpy as np
import pytest

from bolt.bodies.register import RegistrationConfig, RegistrationError, is_anny_topology, register_body
from bolt.bodies.synthetic import other_topology, posed_anny
from bolt.model import Body

#: Bounds of the issue, outside hands and head: mean ≤ 3 mm, p99 ≤ 1.5 cm.
MEAN, P99 = 0.003, 0.015


@pytest.fixture(scope="module")
def truth(foreign_truth):
    return foreign_truth


@pytest.fixture(scope="module")
def decimated_mesh(foreign_mesh):
    return foreign_mesh


@pytest.fixture(scope="module")
def decimated(decimated_mesh):
    given = Body(vertices=decimated_mesh[0], faces=decimated_mesh[1], name="decimated", split_nonmanifold=True)
    return given, register_body(given)


@pytest.fixture(scope="module")
def reposed():
    """A woman in a T-pose (arms raised 45° from the rest pose: 3° below horizontal), decimated,
    eyes and mouth cut open."""
    from bolt.bodies.anny_adapter import anny_faces

    truth_v = posed_anny({"gender": 0.9, "weight": 0.35, "age": 0.55}, arms_deg=45.0, legs_deg=6.0)
    v, f = other_topology(truth_v, anny_faces(), faces_kept=0.45, holes=True)
    given = Body(vertices=v, faces=f, name="reposed")
    return truth_v, given, register_body(given)


def _surface_distance(points, vertices, faces):
    return np.sqrt(igl.point_mesh_squared_distance(points, vertices, faces)[0])


def test_a_decimated_body_is_registered_within_the_bounds_and_keeps_its_own_mesh(truth, decimated):
    given, reg = decimated
    assert not is_anny_topology(given) and is_anny_topology(reg.fitted)
    for way in ("given_to_registered", "registered_to_given"):
        body = reg.report[way]["body"]
        assert body["mean"] <= MEAN and body["p99"] <= P99, (way, body)
    # against the truth, which the registration never saw
    d = _surface_distance(reg.fitted.vertices, truth.vertices, truth.faces)
    assert d.mean() <= MEAN and np.percentile(d, 99) <= P99
    assert np.linalg.norm(reg.fitted.vertices - truth.vertices, axis=1).mean() < 0.01  # the same places
    # the body is the given mesh, rigged, with the truth's landmarks and measurements
    assert reg.body.vertex_count == given.vertex_count and np.array_equal(reg.body.faces, given.faces)
    assert reg.body.is_rigged and reg.body.reference is reg.fitted
    for key in ("pelvis", "knee.L", "ankle.R", "shoulder.L", "neck", "hips", "waist"):
        assert np.linalg.norm(reg.body.landmarks[key] - truth.landmarks[key]) < 0.01, key
    for key in ("height", "bust", "waist", "hips", "inseam"):
        assert reg.body.measurements[key] == pytest.approx(truth.measurements[key], rel=0.02), key


def test_a_reposed_body_with_holes_at_eyes_and_mouth_is_registered(reposed):
    truth_v, given, reg = reposed
    from bolt.bodies.anny_adapter import anny_faces

    assert not given.is_closed  # the holes are open, and handled, not refused
    body = reg.report["given_to_registered"]["body"]
    assert body["mean"] <= MEAN and body["p99"] <= P99, body
    d = _surface_distance(reg.fitted.vertices, truth_v, anny_faces())
    assert d.mean() <= MEAN and np.percentile(d, 99) <= P99
    # the raised arms were found: the wrists are where the truth's are
    wrist = reg.fitted.skin_joints[:, 0] == reg.fitted.skeleton.index("wrist.L")
    truth_wrist, fitted_wrist = truth_v[wrist].mean(axis=0), reg.fitted.vertices[wrist].mean(axis=0)
    assert np.linalg.norm(truth_wrist - fitted_wrist) < 0.02
    assert set(reg.report["given_to_registered"]) >= {"body", "hands", "feet", "head"}


def test_weights_carried_to_the_given_surface_follow_the_bones(decimated):
    """Skinned with the carried weights, the given mesh follows the fitted Anny body: with the
    forearm bent, its vertices stay on the Anny surface posed the same way."""
    from bolt.rig.pose import JointRotation, Pose, skin_points, skinning_matrices

    _, reg = decimated
    body, fitted = reg.body, reg.fitted
    bend = Pose("bend", (JointRotation("lowerarm01.L", (1.0, 0.0, 0.0), -50.0),))
    moved = skin_points(body.vertices, body.skin_joints, body.skin_weights, skinning_matrices(body.skeleton, bend))
    moved_fitted = skin_points(fitted.vertices, fitted.skin_joints, fitted.skin_weights,
                               skinning_matrices(fitted.skeleton, bend))
    d = _surface_distance(moved, moved_fitted, fitted.faces)
    assert np.percentile(d, 99) < 0.005  # the skinned surfaces agree
    assert np.linalg.norm(moved - body.vertices, axis=1).max() > 0.1  # the forearm did move


def test_a_garment_sewn_on_a_registered_body_does_not_enter_the_given_mesh(decimated):
    from bolt.patterns import build_pattern
    from bolt.patterns.sew import sew_pattern

    _, reg = decimated
    from bolt.metrics import mesh_intersections

    body = reg.body
    sewn = sew_pattern(build_pattern("t-shirt", body), body, edge_length=0.05)
    g = sewn.garment
    assert sewn.report["penetration"]["count"] == 0 and sewn.report["self_intersections"] == 0
    assert len(mesh_intersections(g.vertices, g.triangles, body.vertices, body.faces)) == 0  # the given mesh


def test_a_garment_transfers_onto_a_registered_body_as_onto_the_true_one(female_body, truth, decimated):
    """The field is solved between the two Anny meshes (the registered body's reference): the
    garment ends where a transfer onto the truth (the Anny body the mesh was made from) puts
    it, and nothing of it is inside the given mesh; and back, from the registered body (an
    outfit authored on a body of another topology) as from the truth."""
    from bolt.metrics import body_penetration
    from bolt.patterns import build_pattern
    from bolt.patterns.sew import sew_pattern
    from bolt.transfer import transfer_garment
    from bolt.transfer.field import TransferConfig

    _, reg = decimated
    config = TransferConfig(cell_size=0.05, outer_iterations=1, fixed_point_iterations=2)  # coarse: compared alike
    tee = sew_pattern(build_pattern("t-shirt", female_body), female_body, edge_length=0.05).garment
    moved = transfer_garment(tee, female_body, reg.body, config).garments[0]
    onto_truth = transfer_garment(tee, female_body, truth, config).garments[0]
    assert np.percentile(np.linalg.norm(moved.vertices - onto_truth.vertices, axis=1), 95) < 0.01
    assert body_penetration(reg.body.vertices, reg.body.faces, moved.vertices).summary()["count"] <= \
        body_penetration(truth.vertices, truth.faces, onto_truth.vertices).summary()["count"] + 0.01 * tee.vertex_count
    back = transfer_garment(onto_truth, reg.body, female_body, config).garments[0]
    back_truth = transfer_garment(onto_truth, truth, female_body, config).garments[0]
    assert np.percentile(np.linalg.norm(back.vertices - back_truth.vertices, axis=1), 95) < 0.01


def test_a_second_registration_of_the_same_mesh_is_read_from_the_cache(decimated):
    given, reg = decimated
    assert not reg.report["cached"]
    again = register_body(given)
    assert again.report["cached"]  # no fit ran: the stages' seconds are the first registration's
    assert again.report["seconds"]["parametric"] == reg.report["seconds"]["parametric"]
    assert np.array_equal(again.fitted.vertices, reg.fitted.vertices)
    assert np.array_equal(again.body.skin_weights, reg.body.skin_weights)
    assert again.body.landmarks.keys() == reg.body.landmarks.keys()
    other = register_body(given, RegistrationConfig(steps=20))  # other settings: registered anew
    assert not other.report["cached"]


def test_two_people_in_one_mesh_are_refused(truth):
    two = Body(vertices=np.concatenate([truth.vertices, truth.vertices + [1.2, 0.0, 0.0]]),
               faces=np.concatenate([truth.faces, truth.faces + truth.vertex_count]), name="two")
    with pytest.raises(RegistrationError, match="more than one person"):
        register_body(two)


def test_a_mesh_that_is_not_a_person_is_refused_with_the_residual():
    import trimesh

    box = trimesh.creation.box(extents=(0.5, 1.7, 0.3))
    body = Body(vertices=np.asarray(box.vertices) + [0.0, 0.85, 0.0], faces=np.asarray(box.faces), name="box")
    with pytest.raises(RegistrationError, match="Anny does not fit this mesh") as err:
        register_body(body, RegistrationConfig(steps=30))
    assert "mm on average" in str(err.value) and err.value.fix


def test_a_body_that_faces_minus_z_is_refused(truth):
    """Left and right would swap on a body registered the wrong way round: a body turned to face
    -Z is refused with the fix."""
    v, f = other_topology(truth.vertices, truth.faces, faces_kept=0.5)
    turned = Body(vertices=v * [-1.0, 1.0, -1.0], faces=f, name="turned")
    with pytest.raises(RegistrationError, match="faces -Z") as err:
        register_body(turned, use_cache=False)  # refused after the probe, not after the whole fit
    assert "180 degrees" in err.value.fix


@pytest.mark.parametrize("scale, up, message", [(100.0, 1, "Bolt works in metres"), (1.0, 2, "lies along Z")])
def test_a_body_in_centimetres_or_z_up_is_refused_at_the_boundary(truth, tmp_path, scale, up, message):
    from bolt.cli_args import load_body
    from bolt.model import UnitsError

    v = truth.vertices * scale
    if up == 2:
        v = v[:, [0, 2, 1]] * [1.0, 1.0, -1.0]
    path = tmp_path / "bad.obj"
    path.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in v) +
                    "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in truth.faces))
    with pytest.raises(UnitsError, match=message):
        load_body(str(path))


def test_a_non_manifold_body_is_split_not_refused_and_the_surface_is_unchanged():
    import trimesh

    from bolt.model import NonManifoldError
    from bolt.model.mesh import edge_topology
    from meshes import with_a_fin

    box = trimesh.creation.box(extents=(0.5, 1.7, 0.3))
    v, f = with_a_fin(np.asarray(box.vertices) + [0.0, 0.85, 0.0], np.asarray(box.faces))
    with pytest.raises(NonManifoldError, match="shared by 3 faces"):
        Body(vertices=v, faces=f)
    body = Body(vertices=v, faces=f, split_nonmanifold=True)
    (repair,) = body.provenance["repairs"]
    assert repair["repair"] == "split_nonmanifold" and repair["edges"] == 1 and repair["vertices_added"] == 3
    edge_topology(body.faces)  # manifold now
    assert np.allclose(body.vertices[body.faces], v[f])  # every face where it was


def test_bolt_register_writes_the_rigged_scan_and_its_report(decimated, decimated_mesh, tmp_path):
    """The command on an OBJ with a non-manifold spot: it warns, splits it, registers (the same
    mesh as the fixture's, so from the cache), and writes a rigged GLB and the report."""
    import json

    from click.testing import CliRunner

    from bolt.cli import main
    from bolt.io import read_body_glb

    v, f = decimated_mesh
    path = tmp_path / "scan.obj"
    path.write_text("".join(f"v {float(a)!r} {float(b)!r} {float(c)!r}\n" for a, b, c in v) +
                    "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    res = CliRunner().invoke(main, ["register", str(path), "--out", str(tmp_path / "scan.glb")])
    assert res.exit_code == 0, res.output
    assert "1 edges were shared by more than two faces" in res.output  # the warning
    body = read_body_glb(tmp_path / "scan.glb")
    assert body.is_rigged and body.vertex_count == decimated[0].vertex_count == len(v) + 3
    report = json.loads((tmp_path / "scan.report.json").read_text())
    assert report["cached"] and report["given_to_registered"] == decimated[1].report["given_to_registered"]
