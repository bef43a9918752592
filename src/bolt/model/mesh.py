"""Pure array functions on triangle meshes: validation and topology.

Everything here takes plain numpy arrays so that tests can call it on one triangle; the model
classes only cache the results.
"""

from __future__ import annotations

import numpy as np

from .errors import (
    DegenerateTriangleError,
    DuplicateFaceError,
    EmptyMeshError,
    IndexRangeError,
    MeshError,
    NonFiniteError,
    NonManifoldError,
)
from .tol import tol


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def as_points(values, dim: int, *, what: str, file: str | None = None) -> np.ndarray:
    """Check and copy a point array.

    Args:
        values: array-like, shape (n, dim).
        dim: 2 or 3.
        what: the name used in messages, e.g. ``"vertex"`` or ``"pattern coordinate"``.

    Returns:
        A read-only float64 array of shape (n, dim).

    Raises:
        MeshError: wrong shape. NonFiniteError: NaN or infinite values.
    """
    points = np.array(values, dtype=np.float64, copy=True)
    if points.ndim != 2 or points.shape[1] != dim:
        raise MeshError(
            f"{what} array has shape {points.shape}, expected (n, {dim})",
            file=file,
            fix=f"give {dim} coordinates per {what}",
        )
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        i = _first(bad)
        raise NonFiniteError(
            f"{what} has a non-finite coordinate {points[i].tolist()} "
            f"({int(bad.sum())} such {what}s in all)",
            file=file,
            element=f"{what} {i}",
            fix="remove or fix the NaN/Inf values in the exporting tool; Bolt never drops them",
        )
    points.setflags(write=False)
    return points


def as_triangles(values, vertex_count: int, *, file: str | None = None) -> np.ndarray:
    """Check and copy a triangle index array.

    Checks shape, emptiness, index range, repeated indices in a face and duplicate faces.
    Manifoldness needs the edges and is checked by :func:`edge_topology`.

    Returns:
        A read-only int64 array of shape (F, 3).
    """
    faces = np.array(values, copy=True)
    if faces.size == 0:
        raise EmptyMeshError(
            "mesh has no faces", file=file, fix="export the mesh with its triangles"
        )
    if vertex_count == 0:
        raise EmptyMeshError("mesh has no vertices", file=file, fix="export the vertices")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError(
            f"face array has shape {faces.shape}, expected (F, 3)",
            file=file,
            fix="triangulate the mesh before export",
        )
    if not np.issubdtype(faces.dtype, np.integer):
        if not np.all(np.isfinite(faces)) or np.any(faces != np.round(faces)):
            raise IndexRangeError(
                "face indices are not integers", file=file, fix="write integer vertex indices"
            )
    faces = faces.astype(np.int64)
    bad = (faces < 0) | (faces >= vertex_count)
    if bad.any():
        i = _first(bad.any(axis=1))
        raise IndexRangeError(
            f"face refers to vertex {faces[i].tolist()} but the mesh has vertices "
            f"0..{vertex_count - 1}",
            file=file,
            element=f"face {i}",
            fix="re-export the mesh; the file is inconsistent or truncated",
        )
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    if repeated.any():
        i = _first(repeated)
        raise DegenerateTriangleError(
            f"face uses a vertex twice {faces[i].tolist()}",
            file=file,
            element=f"face {i}",
            fix="remove collapsed faces in the modelling tool",
        )
    key = np.sort(faces, axis=1)
    _, first_index, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup_key = key[first_index[_first(counts > 1)]]
        where = np.flatnonzero((key == dup_key).all(axis=1))
        raise DuplicateFaceError(
            f"faces {where.tolist()} use the same vertices {dup_key.tolist()}",
            file=file,
            element=f"face {int(where[1])}",
            fix="delete the duplicate faces",
        )
    faces.setflags(write=False)
    return faces


def triangle_areas(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Triangle areas, shape (F,), for 2D or 3D points [m²]."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    if points.shape[1] == 2:
        u, v = b - a, c - a
        return 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def check_areas(points: np.ndarray, faces: np.ndarray, *, what: str, file: str | None = None) -> None:
    """Raise DegenerateTriangleError for triangles of (near) zero area."""
    areas = triangle_areas(points, faces)
    bad = areas <= tol.min_triangle_area
    if bad.any():
        i = _first(bad)
        raise DegenerateTriangleError(
            f"triangle has zero {what} area ({areas[i]:.3g} m²; {int(bad.sum())} such triangles)",
            file=file,
            element=f"face {i} {faces[i].tolist()}",
            fix="remove collapsed triangles or re-mesh",
        )


def _half_edges(faces: np.ndarray):
    """The faces' half-edges (v0,v1), (v1,v2), (v2,v0), all faces' first edges first: the unique
    undirected edges, each half-edge's edge, each edge's face count, each half-edge's face."""
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges, inverse, counts = np.unique(np.sort(half, axis=1), axis=0, return_inverse=True, return_counts=True)
    return edges, inverse.reshape(-1), counts, np.tile(np.arange(len(faces)), 3)


def edge_topology(faces: np.ndarray, *, file: str | None = None):
    """Unique undirected edges and their adjacent faces.

    Returns:
        edges: (E, 2) int64, sorted vertex pairs.
        edge_faces: (E, 2) int64, the faces on each side; -1 where the edge is a boundary.
        face_edges: (F, 3) int64, edge index of face edge (v0,v1), (v1,v2), (v2,v0).

    Raises:
        NonManifoldError: an edge is shared by more than two faces.
    """
    edges, inverse, counts, face_of = _half_edges(faces)
    if (counts > 2).any():
        e = _first(counts > 2)
        users = np.flatnonzero(inverse == e) % len(faces)
        raise NonManifoldError(
            f"edge {edges[e].tolist()} is shared by {int(counts[e])} faces {users.tolist()}",
            file=file,
            element=f"edge {edges[e].tolist()}",
            fix="split the non-manifold edge; each edge may border at most two triangles",
        )
    order = np.argsort(inverse, kind="stable")
    edge_faces = np.full((len(edges), 2), -1, dtype=np.int64)
    sorted_edges = inverse[order]
    starts = np.searchsorted(sorted_edges, np.arange(len(edges)))
    edge_faces[:, 0] = face_of[order[starts]]
    two = counts == 2
    edge_faces[two, 1] = face_of[order[starts[two] + 1]]
    face_edges = inverse.reshape(3, len(faces)).T.copy()
    return edges, edge_faces, face_edges


def split_nonmanifold(faces: np.ndarray, vertex_count: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Faces with every non-manifold edge split: where more than two faces share an edge, the
    third and later ones get their own copies of their corners, so each edge borders at most two
    faces and the surface itself is unchanged.

    Returns:
        (faces, source, edges): the new faces, the original vertex of every vertex (the first
        ``vertex_count`` are themselves, then the copies), and how many edges were split.
    """
    faces = np.asarray(faces, dtype=np.int64).copy()
    _, inverse, counts, face_of = _half_edges(faces)
    order = np.argsort(inverse, kind="stable")
    rank = np.empty(len(order), dtype=np.int64)  # 0, 1, 2, ... among the faces of the same edge
    starts = np.searchsorted(inverse[order], inverse[order])
    rank[order] = np.arange(len(order)) - starts
    extra = np.unique(face_of[rank >= 2])
    source = np.arange(vertex_count, dtype=np.int64)
    if len(extra):
        copies = faces[extra].ravel()
        faces[extra] = (vertex_count + np.arange(len(copies))).reshape(-1, 3)
        source = np.concatenate([source, copies])
    return faces, source, int((counts > 2).sum())


def boundary_loops(edges: np.ndarray, edge_faces: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """Boundary loops as vertex index arrays, each following the face orientation.

    A loop is closed: its last vertex connects to its first.  Vertices where several loops touch
    (a "bow-tie") are walked once per loop.
    """
    boundary = edge_faces[:, 1] < 0
    if not boundary.any():
        return []
    # Directed boundary half-edges in face order: for face f containing (a, b) as an edge.
    nxt: dict[int, list[int]] = {}
    for e in np.flatnonzero(boundary):
        f = faces[edge_faces[e, 0]]
        a, b = int(edges[e, 0]), int(edges[e, 1])
        for k in range(3):
            if f[k] == a and f[(k + 1) % 3] == b:
                break
        else:
            a, b = b, a
        nxt.setdefault(a, []).append(b)
    loops = []
    while nxt:
        start = min(nxt)
        loop = [start]
        current = start
        while True:
            targets = nxt[current]
            step = targets.pop()
            if not targets:
                del nxt[current]
            if step == start:
                break
            loop.append(step)
            current = step
            if current not in nxt:  # open chain: inconsistent orientation
                break
        loops.append(np.asarray(loop, dtype=np.int64))
    return loops


def connected_groups(pairs: np.ndarray, count: int) -> np.ndarray:
    """Union-find labels of ``count`` items joined by ``pairs`` (k, 2).

    Returns:
        (count,) int64: for each item, the smallest index of its group (itself when alone).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if len(pairs) == 0:
        return np.arange(count, dtype=np.int64)
    graph = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(count, count)
    )
    _, labels = connected_components(graph, directed=False)
    smallest = np.full(labels.max() + 1, count, dtype=np.int64)
    np.minimum.at(smallest, labels, np.arange(count))
    return smallest[labels]


def vertex_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals, shape (V, 3); +Y for isolated vertices."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    out = np.zeros_like(points)
    for k in range(3):
        np.add.at(out, faces[:, k], n)
    length = np.linalg.norm(out, axis=1)
    lonely = length < 1e-20
    out[lonely] = (0.0, 1.0, 0.0)
    length[lonely] = 1.0
    return out / length[:, None]


def signed_volume(points: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume enclosed by a closed, outward-oriented mesh [m³]."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def signed_areas(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Signed areas of 2D triangles [m²], shape (F,): positive when counter-clockwise."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    u, v = b - a, c - a
    return 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])


def face_components(edge_faces: np.ndarray, face_count: int) -> np.ndarray:
    """Edge-connected components of the faces: per face, the smallest face index of its component."""
    interior = edge_faces[edge_faces[:, 1] >= 0]
    return connected_groups(interior, face_count)


def same_direction_edges(faces: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray,
                         face_edges: np.ndarray) -> np.ndarray:
    """Interior edges whose two faces run along them in the same direction, shape (E,) bool.

    In a consistently wound surface each interior edge is walked a→b by one face and b→a by the
    other; where both walk it the same way one of the two faces is wound against the other.
    Boundary edges are False.
    """
    interior = np.flatnonzero(edge_faces[:, 1] >= 0)
    out = np.zeros(len(edges), dtype=bool)
    if len(interior) == 0:
        return out
    forward = []
    for side in (0, 1):
        f = edge_faces[interior, side]
        k = np.argmax(face_edges[f] == interior[:, None], axis=1)
        # edges are sorted pairs: the face walks the edge forward when it starts at the smaller vertex
        forward.append(faces[f, k] == edges[interior, 0])
    out[interior] = forward[0] == forward[1]
    return out


def orientation_classes(edge_faces: np.ndarray, same: np.ndarray, face_count: int):
    """Split each component's faces into the two windings implied by the edges.

    Args:
        same: per edge, True when its two faces run along it in the same direction
            (:func:`same_direction_edges`).

    Returns:
        component: (F,) per face, the label of its edge-connected component.
        flipped: (F,) bool, faces wound against the majority (by count) of their component.
        orientable: (F,) bool, False for faces of a component no winding can make consistent
            (a Möbius strip).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    inner = edge_faces[:, 1] >= 0
    f, g = edge_faces[inner, 0], edge_faces[inner, 1]
    cross = same[inner].astype(np.int64)  # faces on a "same" edge take opposite windings
    n = face_count
    rows = np.concatenate([f, f + n])
    cols = np.concatenate([g + n * cross, g + n * (1 - cross)])
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * n, 2 * n))
    _, labels = connected_components(graph, directed=False)
    keep, other = labels[:n], labels[n:]
    orientable = keep != other
    component = np.minimum(keep, other)
    winding = keep != component  # which of the component's two windings each face has
    count = np.bincount(component, minlength=2 * n).astype(np.int64)
    odd = np.bincount(component, weights=winding, minlength=2 * n).astype(np.int64)
    minority_is_odd = odd <= count - odd
    flipped = np.where(minority_is_odd[component], winding, ~winding) & orientable
    return component, flipped, orientable


def component_signed_volumes(points: np.ndarray, faces: np.ndarray, component: np.ndarray) -> np.ndarray:
    """Signed volume [m³] of each component's faces, indexed by the component labels (F,)."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    per_face = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    return np.bincount(component, weights=per_face, minlength=len(faces))
