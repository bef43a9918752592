"""Body measurements from the mesh and its landmarks, as a tailor would take them.

Girths are tape measures: the perimeter of the convex hull of the torso's cross-section with a
horizontal plane (a tape bridges the hollows, e.g. between the breasts).  Heights of the planes
come from the skeleton's joints, refined by a search for the largest (bust, hips) or smallest
(waist) girth in the landmark's band, as ISO 8559-1 defines them.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from ..model.mesh import signed_volume

#: Average density of the human body [kg/m³], for mass and BMI from the mesh volume.
BODY_DENSITY = 985.0


def plane_cut(vertices: np.ndarray, faces: np.ndarray, height: float):
    """Where the plane y = height cuts a mesh: the faces it crosses [n], per face its two cut
    edges as vertex pairs [n, 2, 2] (in the face's edge order) and the fraction along each edge,
    from its first vertex, where the plane meets it [n, 2]."""
    y = vertices[:, 1] - height
    tri_y = y[faces]
    above = tri_y > 0
    crossed = np.flatnonzero(above.any(axis=1) & ~above.all(axis=1))
    tri, ty, ab = faces[crossed], tri_y[crossed], above[crossed]
    edges = np.zeros((len(tri), 2, 2), dtype=np.int64)
    t = np.zeros((len(tri), 2))
    slot = np.zeros(len(tri), dtype=np.int64)
    for k in range(3):  # each crossed face has exactly two cut edges
        cut = ab[:, k] != ab[:, (k + 1) % 3]
        rows, j = np.flatnonzero(cut), slot[cut]
        ya, yb = ty[cut, k], ty[cut, (k + 1) % 3]
        edges[rows, j] = np.stack([tri[cut, k], tri[cut, (k + 1) % 3]], axis=1)
        t[rows, j] = ya / (ya - yb)
        slot[cut] += 1
    return crossed, edges, t


def cross_section(vertices: np.ndarray, faces: np.ndarray, height: float) -> np.ndarray:
    """Segments where the plane y = height cuts the mesh, shape [n, 2, 2] in (x, z) [m]."""
    _, edges, t = plane_cut(vertices, faces, height)
    a, b = vertices[edges[..., 0]], vertices[edges[..., 1]]
    return (a + t[..., None] * (b - a))[..., [0, 2]]


def _contains(segments: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Per-segment crossing of a +x ray from ``point`` (even-odd test on unordered segments)."""
    a, b = segments[:, 0], segments[:, 1]
    straddle = (a[:, 1] > point[1]) != (b[:, 1] > point[1])
    t = (point[1] - a[:, 1]) / np.where(straddle, b[:, 1] - a[:, 1], 1.0)
    x = a[:, 0] + t * (b[:, 0] - a[:, 0])
    return straddle & (x > point[0])


def _loops(segments: np.ndarray) -> np.ndarray:
    """Connected-component label of each segment (segments sharing an end point)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    ends = np.round(segments.reshape(-1, 2) / 1e-7).astype(np.int64)
    _, node = np.unique(ends, axis=0, return_inverse=True)
    node = node.reshape(-1, 2)
    n = node.max() + 1
    graph = coo_matrix((np.ones(len(node)), (node[:, 0], node[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels[node[:, 0]]


def girth(vertices: np.ndarray, faces: np.ndarray, height: float, centre_xz: np.ndarray) -> float:
    """Tape-measure girth [m] of the loop(s) around ``centre_xz`` at y = height; 0 if none."""
    segments = cross_section(vertices, faces, height)
    if len(segments) == 0:
        return 0.0
    labels = _loops(segments)
    crossings = _contains(segments, np.asarray(centre_xz, dtype=np.float64))
    inside = np.bincount(labels, weights=crossings.astype(np.float64)) % 2 == 1
    chosen = inside[labels]
    if not chosen.any():
        return 0.0
    pts = segments[chosen].reshape(-1, 2)
    return float(ConvexHull(pts).area)  # in 2D, "area" is the perimeter


def _extreme_girth(vertices, faces, low, high, centre_xz, mode, step=0.005):
    heights = np.arange(low, high + 1e-9, step)
    values = np.array([girth(vertices, faces, h, centre_xz) for h in heights])
    i = int(np.argmax(values) if mode == "max" else np.argmin(np.where(values > 0, values, np.inf)))
    return float(values[i]), float(heights[i])


def measure_body(vertices: np.ndarray, faces: np.ndarray, landmarks) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """Tailoring measurements [m] and BMI of a closed body mesh in Bolt's frame.

    Args:
        vertices: [V, 3] m, +Y up, feet on y = 0.  faces: [F, 3], outward.
        landmarks: the joint origins named by :data:`bolt.bodies.anny_adapter.LANDMARK_JOINTS`
            (pelvis, chest, spine-mid, shoulders, elbows, wrists, knees).

    Returns:
        measurements: height, bust, waist, hip girths, shoulder width, arm length, inseam
            [m]; volume [m³], mass [kg] and BMI [kg/m²] (mass = volume × 985 kg/m³).
        landmarks: the heights found, as points: ``crotch``, ``bust``, ``waist``, ``hips``.
    """
    v, f, lm = vertices, faces, landmarks
    height = float(v[:, 1].max() - v[:, 1].min())
    centre = lambda key: lm[key][[0, 2]]  # noqa: E731

    near_mid = (np.abs(v[:, 0]) < 0.01) & (v[:, 1] > lm["knee.L"][1]) & (v[:, 1] < lm["chest"][1])
    crotch_y = float(v[near_mid, 1].min())
    shoulder_y = 0.5 * (lm["shoulder.L"][1] + lm["shoulder.R"][1])
    torso = shoulder_y - crotch_y

    # bust/chest: largest girth in the upper chest band, below the armpits
    bust, bust_y = _extreme_girth(v, f, crotch_y + 0.58 * torso, crotch_y + 0.80 * torso, centre("chest"), "max")
    # hips: largest girth between crotch and the top of the pelvis
    hips, hips_y = _extreme_girth(v, f, crotch_y + 0.04 * torso, crotch_y + 0.30 * torso, centre("pelvis"), "max")
    # natural waist: smallest girth between hips and bust
    waist, waist_y = _extreme_girth(v, f, hips_y + 0.08 * torso, bust_y - 0.08 * torso, centre("spine-mid"), "min")

    arm = lambda s: float(  # noqa: E731
        np.linalg.norm(lm[f"elbow.{s}"] - lm[f"shoulder.{s}"]) + np.linalg.norm(lm[f"wrist.{s}"] - lm[f"elbow.{s}"])
    )
    volume = abs(signed_volume(v, f))
    mass = volume * BODY_DENSITY
    measurements = {
        "height": height,
        "bust": bust,
        "waist": waist,
        "hips": hips,
        "shoulder_width": float(np.linalg.norm(lm["shoulder.L"] - lm["shoulder.R"])),
        "arm_length": 0.5 * (arm("L") + arm("R")),
        "inseam": crotch_y - float(v[:, 1].min()),
        "volume": volume,
        "mass": mass,
        "bmi": mass / height**2,
    }
    on_axis = lambda y, key: np.array([lm[key][0], y, lm[key][2]])  # noqa: E731
    landmarks = {
        "crotch": on_axis(crotch_y, "pelvis"),
        "bust": on_axis(bust_y, "chest"),
        "waist": on_axis(waist_y, "spine-mid"),
        "hips": on_axis(hips_y, "pelvis"),
    }
    return measurements, landmarks
