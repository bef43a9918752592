"""Headless images by ray casting triangle meshes with Warp (CPU or CUDA).

Orthographic camera, soft shading of the vertex normals (smooth: a 2.5 cm garment reads as cloth,
not as its facets): a key light, a fill light and sky/ground ambient, so shapes read clearly
without a GPU or a display.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from ..model.appearance import BODY_RGB
from ..model.mesh import vertex_normals


@wp.kernel
def raycast_kernel(
    mesh: wp.uint64,
    indices: wp.array(dtype=wp.int32),
    vertex_normal: wp.array(dtype=wp.vec3),
    face_color: wp.array(dtype=wp.vec3),
    origin: wp.vec3,
    right: wp.vec3,
    up: wp.vec3,
    forward: wp.vec3,
    pixel: float,
    width: int,
    height: int,
    background: wp.vec3,
    # outputs
    image: wp.array(dtype=wp.vec3),
):
    """One orthographic ray per pixel; Lambert key + fill + hemisphere ambient shading of the
    vertex normals interpolated at the hit (smooth shading: the surface, not its triangles)."""
    tid = wp.tid()
    px = tid % width
    py = tid // width
    start = (origin + right * ((float(px) + 0.5 - 0.5 * float(width)) * pixel)
             + up * ((0.5 * float(height) - float(py) - 0.5) * pixel))
    q = wp.mesh_query_ray(mesh, start, forward, 1.0e6)
    color = background
    if q.result:
        face_n = wp.normalize(q.normal)
        # the vertices' normals at the hit, with mesh_eval_position's barycentric convention
        n = (vertex_normal[indices[3 * q.face]] * q.u + vertex_normal[indices[3 * q.face + 1]] * q.v
             + vertex_normal[indices[3 * q.face + 2]] * (1.0 - q.u - q.v))
        if wp.dot(n, face_n) <= 0.0 or wp.length(n) < 1.0e-6:
            n = face_n  # a fold sharper than the normals can follow
        n = wp.normalize(n)
        if wp.dot(face_n, forward) > 0.0:
            n = -n  # the side of a sheet (cloth) that faces the camera
        key = wp.normalize(-forward + up * 0.8 + right * 0.5)
        fill = wp.normalize(-forward - right * 0.7 + up * 0.1)
        diffuse = 0.62 * wp.max(wp.dot(n, key), 0.0) + 0.22 * wp.max(wp.dot(n, fill), 0.0)
        ambient = 0.22 + 0.12 * wp.dot(n, up)
        base = face_color[q.face]
        color = base * (diffuse + ambient)
    image[tid] = color


#: Default colours (sRGB in [0, 1], shaded as given): skin for bodies, a blue for garments.
BODY_COLOR = tuple(BODY_RGB)
GARMENT_COLOR = (0.25, 0.45, 0.75)


@dataclass(frozen=True)
class View:
    """Camera direction: ``forward`` is where the camera looks, ``up`` the screen's up."""

    forward: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)


VIEWS = {
    "front": View((0.0, 0.0, -1.0)),
    "back": View((0.0, 0.0, 1.0)),
    "side": View((-1.0, 0.0, 0.0)),
}


def render(meshes: list[tuple[np.ndarray, np.ndarray, tuple[float, float, float]]], *, view: str | View = "front",
           height: int = 512, margin: float = 0.05, background=(1.0, 1.0, 1.0), device=None) -> np.ndarray:
    """Render (vertices [V,3] m, faces [F,3], RGB colour) meshes to an 8-bit image [H, W, 3].

    The image is framed on the meshes' bounding box; the width follows its aspect ratio.
    """
    v = wp.get_device(device)
    cam = VIEWS[view] if isinstance(view, str) else view
    forward = np.asarray(cam.forward, np.float64)
    forward /= np.linalg.norm(forward)
    up = np.asarray(cam.up, np.float64)
    up = up - forward * (up @ forward)
    up /= np.linalg.norm(up)
    right = np.cross(forward, up)
    points = np.concatenate([m[0] for m in meshes])
    offsets = np.cumsum([0] + [len(m[0]) for m in meshes])[:-1]
    faces = np.concatenate([np.asarray(m[1]) + o for m, o in zip(meshes, offsets)])
    colors = np.concatenate([np.tile(np.asarray(m[2], np.float32), (len(m[1]), 1)) for m in meshes])
    normals = np.concatenate([vertex_normals(np.asarray(m[0], np.float64), np.asarray(m[1])) for m in meshes])
    sx, sy, sz = points @ right, points @ up, points @ forward
    span_x, span_y = np.ptp(sx), np.ptp(sy)
    pixel = span_y * (1 + 2 * margin) / height
    width = max(8, int(np.ceil(span_x * (1 + 2 * margin) / pixel)))
    centre = right * (sx.min() + sx.max()) / 2 + up * (sy.min() + sy.max()) / 2 + forward * (sz.min() - 1.0)
    indices = wp.array(faces.astype(np.int32).reshape(-1), dtype=wp.int32, device=v)
    mesh = wp.Mesh(points=wp.array(points.astype(np.float32), dtype=wp.vec3, device=v), indices=indices)
    image = wp.zeros(width * height, dtype=wp.vec3, device=v)
    wp.launch(raycast_kernel, dim=width * height,
              inputs=[mesh.id, indices, wp.array(normals.astype(np.float32), dtype=wp.vec3, device=v),
                      wp.array(colors, dtype=wp.vec3, device=v), wp.vec3(*centre), wp.vec3(*right),
                      wp.vec3(*up), wp.vec3(*forward), float(pixel), width, height, wp.vec3(*background)],
              outputs=[image], device=v)
    rgb = np.clip(image.numpy().reshape(height, width, 3), 0.0, 1.0)
    return (rgb * 255 + 0.5).astype(np.uint8)


def save_png(path, image: np.ndarray) -> None:
    """Write an RGB image atomically as PNG."""
    import io

    from PIL import Image

    from ..io.atomic import write_bytes_atomic

    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="PNG")
    write_bytes_atomic(path, buf.getvalue())


def render_bodies_side_by_side(bodies, *, height: int = 640, gap: float = 0.15, view: str = "front",
                               color=BODY_COLOR) -> np.ndarray:
    """The bodies in a row along +X (left to right on screen in the front view), one common scale."""
    meshes, x = [], 0.0
    for b in bodies:
        v = b.vertices.copy()
        v[:, 0] += x - v[:, 0].min()
        meshes.append((v, b.faces, color))
        x = v[:, 0].max() + gap
    return render(meshes, view=view, height=height)
