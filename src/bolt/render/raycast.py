"""Headless images by ray casting triangle meshes with Warp (CPU or CUDA).

Orthographic camera, soft shading of the vertex normals (smooth: a 2.5 cm garment reads as cloth,
not as its facets): a key light, a fill light and sky/ground ambient, so shapes read clearly
without a GPU or a display.

With ``ground`` (the floor's height) the camera looks down by :data:`GROUND_ELEVATION` and a
floor disc is drawn under the meshes with their soft shadow on it: the share of
:data:`SHADOW_RAYS` rays from each floor point towards an overhead light that the meshes block.
The shadow shows where the character stands and whether the cloth touches the ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from ..model.appearance import BODY_RGB
from ..model.mesh import vertex_normals

#: How far above the floor [m] a mesh still shades it (the shadow fades out with that distance).
SHADOW_REACH = wp.constant(0.6)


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
    floor: wp.vec4,  # centre x, floor height, centre z, radius (radius 0: no floor)
    shadow_dirs: wp.array(dtype=wp.vec3),
    # outputs
    image: wp.array(dtype=wp.vec3),
):
    """One orthographic ray per pixel; Lambert key + fill + hemisphere ambient shading of the
    vertex normals interpolated at the hit (smooth shading: the surface, not its triangles).
    Where the ray meets the floor disc before any mesh: the floor, darkened by the share of the
    ``shadow_dirs`` rays from that point that a mesh blocks, faded into the background at the
    disc's rim."""
    tid = wp.tid()
    px = tid % width
    py = tid // width
    start = (origin + right * ((float(px) + 0.5 - 0.5 * float(width)) * pixel)
             + up * ((0.5 * float(height) - float(py) - 0.5) * pixel))
    q = wp.mesh_query_ray(mesh, start, forward, 1.0e6)
    color = background
    on_floor = False
    if floor[3] > 0.0 and forward[1] < 0.0:
        t = (floor[1] - start[1]) / forward[1]
        if t > 0.0 and (not q.result or t < q.t):
            hit = start + forward * t
            r = wp.length(wp.vec2(hit[0] - floor[0], hit[2] - floor[2])) / floor[3]
            if r < 1.0:
                on_floor = True
                blocked = float(0.0)
                origin_up = hit + wp.vec3(0.0, 1.0e-4, 0.0)
                for k in range(shadow_dirs.shape[0]):
                    s = wp.mesh_query_ray(mesh, origin_up, shadow_dirs[k], SHADOW_REACH)
                    if s.result:
                        # near occluders shade most: a contact shadow, not sharp copies of the hands
                        w = 1.0 - s.t / SHADOW_REACH
                        blocked += w
                lit = 1.0 - 0.9 * blocked / float(shadow_dirs.shape[0])
                fade = wp.clamp((r - 0.7) / 0.3, 0.0, 1.0)
                fade = fade * fade * (3.0 - 2.0 * fade)
                ground = wp.vec3(0.86, 0.86, 0.88) * lit
                color = ground * (1.0 - fade) + background * fade
    if q.result and not on_floor:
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


#: How far the camera looks down when a floor is drawn [degrees]: enough to show the shadow round
#: the feet, little enough that the views still read as front, side and back.
GROUND_ELEVATION = 12.0
#: Rays per floor pixel towards the overhead light: a cone of 40° half-angle, tilted 10° away
#: from the camera, sampled on a fixed spiral (the same image every run).
SHADOW_RAYS = 24


def shadow_directions(forward: np.ndarray, count: int = SHADOW_RAYS, spread_deg: float = 40.0,
                      tilt_deg: float = 10.0) -> np.ndarray:
    """Unit rays [count, 3] from the floor towards an area light above it, tilted away from the
    camera (``forward``: the camera's horizontal direction), so that the soft shadow falls a
    little towards the viewer, in front of the feet, where the view sees it."""
    f = np.array([forward[0], 0.0, forward[2]], dtype=np.float64)
    f = f / np.linalg.norm(f) if np.linalg.norm(f) > 1e-9 else np.array([0.0, 0.0, -1.0])
    tilt = np.radians(tilt_deg)
    axis = np.array([0.0, np.cos(tilt), 0.0]) + f * np.sin(tilt)
    a = np.cross(axis, [1.0, 0.0, 0.0])
    a = a / np.linalg.norm(a) if np.linalg.norm(a) > 1e-9 else np.array([0.0, 0.0, 1.0])
    b = np.cross(axis, a)
    k = np.arange(count) + 0.5
    radius = np.tan(np.radians(spread_deg)) * np.sqrt(k / count)
    angle = k * np.pi * (3.0 - np.sqrt(5.0))  # golden-angle spiral over the disc
    dirs = axis + radius[:, None] * (np.cos(angle)[:, None] * a + np.sin(angle)[:, None] * b)
    return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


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
           height: int = 512, margin: float = 0.05, background=(1.0, 1.0, 1.0), ground: float | None = None,
           device=None) -> np.ndarray:
    """Render (vertices [V,3] m, faces [F,3], RGB colour) meshes to an 8-bit image [H, W, 3].

    The image is framed on the meshes' bounding box (and the floor disc, with ``ground``); the
    width follows its aspect ratio.  ``ground``: the floor's height [m] (+Y up), drawn as a disc
    round the meshes' footprint with their soft shadow, seen from :data:`GROUND_ELEVATION` above
    the horizon; None: no floor, a level camera.
    """
    v = wp.get_device(device)
    cam = VIEWS[view] if isinstance(view, str) else view
    forward = np.asarray(cam.forward, np.float64)
    forward /= np.linalg.norm(forward)
    level = forward.copy()
    if ground is not None:
        e = np.radians(GROUND_ELEVATION)
        forward = forward * np.cos(e) - np.array([0.0, 1.0, 0.0]) * np.sin(e)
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
    floor = wp.vec4(0.0, 0.0, 0.0, 0.0)
    framed = points
    if ground is not None:
        lo, hi = points.min(axis=0), points.max(axis=0)
        cx, cz = (lo[0] + hi[0]) / 2, (lo[2] + hi[2]) / 2
        radius = max(0.25, 0.6 * float(max(hi[0] - lo[0], hi[2] - lo[2])))
        floor = wp.vec4(float(cx), float(ground), float(cz), radius)
        ring = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
        rim = np.stack([cx + 0.8 * radius * np.cos(ring), np.full(64, float(ground)), cz + 0.8 * radius * np.sin(ring)], 1)
        framed = np.concatenate([points, rim])
    sx, sy, sz = framed @ right, framed @ up, framed @ forward
    span_x, span_y = np.ptp(sx), np.ptp(sy)
    pixel = span_y * (1 + 2 * margin) / height
    width = max(8, int(np.ceil(span_x * (1 + 2 * margin) / pixel)))
    centre = right * (sx.min() + sx.max()) / 2 + up * (sy.min() + sy.max()) / 2 + forward * (sz.min() - 1.0)
    indices = wp.array(faces.astype(np.int32).reshape(-1), dtype=wp.int32, device=v)
    mesh = wp.Mesh(points=wp.array(points.astype(np.float32), dtype=wp.vec3, device=v), indices=indices)
    image = wp.zeros(width * height, dtype=wp.vec3, device=v)
    dirs = shadow_directions(level) if ground is not None else np.zeros((0, 3))
    wp.launch(raycast_kernel, dim=width * height,
              inputs=[mesh.id, indices, wp.array(normals.astype(np.float32), dtype=wp.vec3, device=v),
                      wp.array(colors, dtype=wp.vec3, device=v), wp.vec3(*centre), wp.vec3(*right),
                      wp.vec3(*up), wp.vec3(*forward), float(pixel), width, height, wp.vec3(*background),
                      floor, wp.array(dirs.astype(np.float32), dtype=wp.vec3, device=v)],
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
