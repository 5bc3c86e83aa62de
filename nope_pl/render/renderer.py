"""Headless offscreen renderer: moderngl over EGL (Mesa llvmpipe on CPU).

Conventions: poses are ``T_cam_obj`` in the OpenCV camera frame (+x right, +y down, +z
forward) and intrinsics are OpenCV ``K`` with pixel centres at integer coordinates (pixel
(u, v) covers [u - 0.5, u + 0.5]). The OpenGL frame appears only here, via
:func:`nope_pl.geometry.opencv_to_opengl`. Row 0 of every output is the top of the image.

Outputs per view: RGBA uint8 with straight (not premultiplied) alpha and a transparent
background, anti-aliased by supersampling (rendered at ``supersample`` times the size, then
box-filtered; on llvmpipe this is several times cheaper than MSAA); depth float32 = camera z of
the surface seen at the pixel centre (0 for background); mask = depth > 0. Depth and mask come
from a second pass at the output resolution, so they are exact pinhole samples at pixel
centres.

The camera rule shared by the dataset, templates and re-rendering: objects are normalised to a
bounding-box diagonal of 1 (a bounding sphere of radius 0.5 about the origin), the camera sits at
:func:`default_camera_distance` and :func:`default_intrinsics` makes that sphere span
:data:`BOUNDING_SPHERE_FILL` of the image, so no normalised object can leave the frame.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import cv2
import numpy as np
import torch
import trimesh

from nope_pl.geometry import opencv_to_opengl

__all__ = [
    "CAMERA_DISTANCE",
    "BOUNDING_SPHERE_FILL",
    "EGLUnavailableError",
    "Light",
    "LIGHT_BOUNDS",
    "RenderResult",
    "Renderer",
    "default_camera_distance",
    "default_intrinsics",
    "egl_available",
    "opengl_projection",
    "sample_light",
]

#: Camera distance from the object centre, in units of the object's bounding-box diagonal.
CAMERA_DISTANCE = 2.0
#: Fraction of the image width (smaller side) spanned by the projected bounding sphere. Below 1
#: so that even anti-aliased silhouettes keep >= ~2 px from the border at 64 px: a view that
#: touches the border then means a bug (a mesh not normalised), never a legitimate pose.
BOUNDING_SPHERE_FILL = 0.94
#: Radius of the bounding sphere of a normalised object (bbox diagonal 1).
OBJECT_RADIUS = 0.5

EGL_INSTALL_HINT = (
    "Offscreen rendering needs EGL with an OpenGL 3.3 driver. On Debian/Ubuntu install it with\n"
    "    sudo apt-get install libegl1 libgl1\n"
    "(Mesa's llvmpipe then renders on the CPU, no GPU or display needed)."
)


class EGLUnavailableError(RuntimeError):
    """No headless OpenGL context could be created (EGL / Mesa missing)."""


def default_camera_distance() -> float:
    """Camera distance (object units) used for every benchmark image."""
    return CAMERA_DISTANCE


def default_intrinsics(image_size: int | tuple[int, int], dtype=torch.float64) -> torch.Tensor:
    """(3, 3) OpenCV K of the benchmark camera for ``image_size`` (S or (W, H)) pixels.

    The principal point is the image centre ((W - 1) / 2, (H - 1) / 2); the focal length makes
    the bounding sphere of a normalised object at :func:`default_camera_distance` span
    :data:`BOUNDING_SPHERE_FILL` of the smaller image side.
    """
    W, H = (image_size, image_size) if isinstance(image_size, int) else image_size
    tan_half = math.tan(math.asin(OBJECT_RADIUS / CAMERA_DISTANCE))
    f = BOUNDING_SPHERE_FILL * min(W, H) / 2 / tan_half
    return torch.tensor([[f, 0, (W - 1) / 2], [0, f, (H - 1) / 2], [0, 0, 1]], dtype=dtype)


def opengl_projection(
    K: np.ndarray, width: int, height: int, near: float, far: float
) -> np.ndarray:
    """(4, 4) OpenGL projection for OpenCV intrinsics, mapping image row 0 to NDC y = -1.

    With this mapping the framebuffer's first row (what ``read`` returns first) is the top of
    the image, so no flip is needed (the winding flips instead; face culling is off).
    """
    fx, s, cx = K[0]
    fy, cy = K[1, 1], K[1, 2]
    return np.array(
        [
            [2 * fx / width, -2 * s / width, 1 - 2 * (cx + 0.5) / width, 0],
            [0, -2 * fy / height, 1 - 2 * (cy + 0.5) / height, 0],
            [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
            [0, 0, -1, 0],
        ]
    )


@dataclass(frozen=True)
class Light:
    """A directional key light plus ambient fill, Blinn-Phong.

    ``direction`` points from the surface towards the light, in the OpenCV camera frame
    (``frame="camera"``: the light moves with the camera) or the object frame
    (``frame="object"``: fixed to the object, shading changes with the view).
    """

    direction: tuple[float, float, float] = (-0.35, -0.55, -0.75)  # upper left, camera side
    frame: Literal["camera", "object"] = "camera"
    ambient: float = 0.35
    diffuse: float = 0.7
    specular: float = 0.15
    shininess: float = 24.0
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)


#: Bounds within which :func:`sample_light` randomises the light.
LIGHT_BOUNDS = {
    "elevation_deg": (10.0, 70.0),  # key light above the view axis (image up)
    "azimuth_deg": (-60.0, 60.0),  # left/right of the view axis
    "ambient": (0.25, 0.45),
    "diffuse": (0.55, 0.85),
    "specular": (0.0, 0.3),
    "shininess": (8.0, 48.0),
    "colour_jitter": 0.08,  # per-channel multiplicative tint
}


def sample_light(rng: np.random.Generator) -> Light:
    """A random camera-frame light within :data:`LIGHT_BOUNDS` (always on the camera side)."""
    b = LIGHT_BOUNDS
    el = math.radians(rng.uniform(*b["elevation_deg"]))
    az = math.radians(rng.uniform(*b["azimuth_deg"]))
    # towards the light, OpenCV camera: -z is back towards the camera, -y is image up
    direction = (
        math.cos(el) * math.sin(az),
        -math.sin(el),
        -math.cos(el) * math.cos(az),
    )
    tint = 1 + rng.uniform(-b["colour_jitter"], b["colour_jitter"], 3)
    return Light(
        direction=tuple(float(d) for d in direction),
        ambient=float(rng.uniform(*b["ambient"])),
        diffuse=float(rng.uniform(*b["diffuse"])),
        specular=float(rng.uniform(*b["specular"])),
        shininess=float(rng.uniform(*b["shininess"])),
        colour=tuple(float(c) for c in tint / tint.max()),
    )


class RenderResult(NamedTuple):
    """Rendered views; a (4, 4) pose gives unbatched arrays (no leading N)."""

    rgba: np.ndarray  # (N, H, W, 4) uint8, straight alpha
    depth: np.ndarray | None  # (N, H, W) float32 camera z, 0 = background; None: not computed
    mask: np.ndarray  # (N, H, W) bool: depth > 0, or alpha >= 128 without depth


_VERTEX_SHADER = """
#version 330
uniform mat4 mv;   // object -> OpenGL camera
uniform mat4 mvp;  // projection @ mv
in vec3 in_position;
in vec3 in_normal;
in vec3 in_colour;
out vec3 v_position;
out vec3 v_normal;
out vec3 v_colour;
void main() {
    vec4 p = mv * vec4(in_position, 1.0);
    v_position = p.xyz;
    v_normal = mat3(mv) * in_normal;
    v_colour = in_colour;
    gl_Position = mvp * vec4(in_position, 1.0);
}
"""

_COLOUR_SHADER = """
#version 330
uniform vec3 light_direction;  // OpenGL camera frame, unit, towards the light
uniform vec3 light_colour;
uniform float ambient;
uniform float diffuse;
uniform float specular;
uniform float shininess;
in vec3 v_position;
in vec3 v_normal;
in vec3 v_colour;
out vec4 f_colour;
void main() {
    vec3 n = normalize(v_normal);
    vec3 view = normalize(-v_position);
    if (dot(n, view) < 0.0) n = -n;  // two-sided: shade the side facing the camera
    float ndl = max(dot(n, light_direction), 0.0);
    vec3 h = normalize(light_direction + view);
    float spec = ndl > 0.0 ? pow(max(dot(n, h), 0.0), shininess) : 0.0;
    vec3 c = v_colour * (ambient + diffuse * ndl) * light_colour + specular * spec * light_colour;
    f_colour = vec4(clamp(c, 0.0, 1.0), 1.0);
}
"""

_DEPTH_VERTEX_SHADER = """
#version 330
uniform mat4 mv;
uniform mat4 mvp;
in vec3 in_position;
out float v_depth;
void main() {
    v_depth = -(mv * vec4(in_position, 1.0)).z;  // OpenCV camera z
    gl_Position = mvp * vec4(in_position, 1.0);
}
"""

_DEPTH_SHADER = """
#version 330
in float v_depth;
out float f_depth;
void main() {
    f_depth = v_depth;
}
"""


#: GL contexts alive in this process, and whether one was ever created: Mesa keeps driver
#: threads and locks after a context is released, so a process that has used GL is not forked.
_LIVE_CONTEXTS = 0
_EVER_CREATED = False


def live_contexts() -> int:
    return _LIVE_CONTEXTS


def gl_was_used() -> bool:
    """Whether this process has created a GL context (then it must not be forked)."""
    return _EVER_CREATED


def _create_context():
    try:
        import moderngl
    except ImportError as e:  # pragma: no cover - moderngl is a dependency
        raise EGLUnavailableError(f"moderngl is not installed ({e}).\n{EGL_INSTALL_HINT}") from e
    try:
        return moderngl.create_context(standalone=True, backend="egl", require=330)
    except Exception as e:
        raise EGLUnavailableError(
            f"could not create a headless OpenGL context through EGL: {e}\n{EGL_INSTALL_HINT}"
        ) from e


@functools.cache
def egl_available() -> tuple[bool, str]:
    """Whether a headless context can be created here, and why not (for test skips)."""
    global _EVER_CREATED
    try:
        ctx = _create_context()
    except EGLUnavailableError as e:
        return False, str(e)
    _EVER_CREATED = True
    ctx.release()
    return True, ""


def _as_numpy(x) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        return x.detach().cpu().double().numpy()
    return np.asarray(x, dtype=np.float64)


def _mesh_arrays(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Interleaved (V, 9) float32 [position, normal, colour] and (F, 3) uint32 indices."""
    from nope_pl.render.procedural.meshes import DEFAULT_COLOUR, mesh_vertex_colours

    vertices = np.asarray(mesh.vertices, dtype=np.float32)
    faces = np.asarray(mesh.faces, dtype=np.uint32)
    if mesh.visual is not None and mesh.visual.kind == "face":
        # per-face colours: give every face its own corners
        colours = np.repeat(np.asarray(mesh.visual.face_colors)[:, :3], 3, axis=0) / 255.0
        normals = np.repeat(np.asarray(mesh.face_normals), 3, axis=0)
        vertices = vertices[faces.reshape(-1)]
        faces = np.arange(len(vertices), dtype=np.uint32).reshape(-1, 3)
    else:
        normals = np.asarray(mesh.vertex_normals)
        c = mesh_vertex_colours(mesh)
        colours = (
            np.broadcast_to(DEFAULT_COLOUR, (len(vertices), 3))
            if c is None or len(c) != len(vertices)
            else c[:, :3] / 255.0
        )
    data = np.concatenate([vertices, normals, colours], axis=1).astype(np.float32)
    return np.ascontiguousarray(data), np.ascontiguousarray(faces)


def _unpremultiply(rgba: np.ndarray) -> None:
    """In place: (H, W, 4) uint8 premultiplied (box-filtered over a clear background) -> straight.

    Only partially covered pixels (silhouette edges) change; opaque and empty ones do not.
    """
    alpha = rgba[..., 3]
    edge = (alpha > 0) & (alpha < 255)
    if edge.any():
        a = alpha[edge].astype(np.float32)[:, None]
        rgba[..., :3][edge] = np.minimum(
            np.round(rgba[..., :3][edge].astype(np.float32) * 255 / a), 255
        ).astype(np.uint8)


class Renderer:
    """Offscreen renderer of coloured meshes; one GL context per instance (per process).

    Use as a context manager (``with Renderer(128) as r: r.render(...)``) or call
    :meth:`release`. The context is created lazily on first use, so a Renderer can be built
    before a fork but must only be used in the process that renders.

    Args:
        image_size: S (square) or (W, H) in pixels.
        supersample: the colour image is rendered at this many times the output size and
            box-filtered down (1 disables anti-aliasing).
        near, far: clipping planes (camera z, object units).
    """

    def __init__(
        self,
        image_size: int | tuple[int, int],
        supersample: int = 2,
        near: float = 0.05,
        far: float = 100.0,
    ) -> None:
        self.width, self.height = (
            (image_size, image_size) if isinstance(image_size, int) else tuple(image_size)
        )
        if supersample < 1:
            raise ValueError(f"supersample must be >= 1, got {supersample}")
        self.supersample = int(supersample)
        self.near, self.far = near, far
        self._ctx = None
        self._cached_mesh = None  # (mesh, vao, buffers): re-rendering one mesh skips the upload

    # context lifecycle -------------------------------------------------------------------
    def __enter__(self) -> Renderer:
        self._ensure_context()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def release(self) -> None:
        global _LIVE_CONTEXTS
        if self._ctx is not None:
            with self._ctx:
                self._drop_cached_mesh()
            self._ctx.release()
            self._ctx = None
            _LIVE_CONTEXTS -= 1

    def _ensure_context(self) -> None:
        global _LIVE_CONTEXTS, _EVER_CREATED
        if self._ctx is not None:
            return
        ctx = _create_context()
        _LIVE_CONTEXTS += 1
        _EVER_CREATED = True
        size = (self.width, self.height)
        ss = self.supersample
        big = (self.width * ss, self.height * ss)
        self._colour_prog = ctx.program(
            vertex_shader=_VERTEX_SHADER, fragment_shader=_COLOUR_SHADER
        )
        self._depth_prog = ctx.program(
            vertex_shader=_DEPTH_VERTEX_SHADER, fragment_shader=_DEPTH_SHADER
        )
        self._colour_fbo = ctx.framebuffer(
            color_attachments=[ctx.renderbuffer(big, 4)],
            depth_attachment=ctx.depth_renderbuffer(big),
        )
        self._big = np.empty((big[1], big[0], 4), np.uint8)
        self._depth_fbo = ctx.framebuffer(
            color_attachments=[ctx.renderbuffer(size, 1, dtype="f4")],
            depth_attachment=ctx.depth_renderbuffer(size),
        )
        self._ctx = ctx

    def _drop_cached_mesh(self) -> None:
        if self._cached_mesh is not None:
            for obj in self._cached_mesh[1:]:
                for o in obj if isinstance(obj, tuple) else (obj,):
                    o.release()
            self._cached_mesh = None

    def _vertex_arrays(self, mesh: trimesh.Trimesh):
        if self._cached_mesh is not None and self._cached_mesh[0] is mesh:
            return self._cached_mesh[1]
        self._drop_cached_mesh()
        data, faces = _mesh_arrays(mesh)
        ctx = self._ctx
        vbo, ibo = ctx.buffer(data.tobytes()), ctx.buffer(faces.tobytes())
        vaos = (
            ctx.vertex_array(
                self._colour_prog,
                [(vbo, "3f 3f 3f", "in_position", "in_normal", "in_colour")],
                index_buffer=ibo,
            ),
            ctx.vertex_array(self._depth_prog, [(vbo, "3f 24x", "in_position")], index_buffer=ibo),
        )
        self._cached_mesh = (mesh, vaos, (vbo, ibo))
        return vaos

    # rendering ---------------------------------------------------------------------------
    def render(
        self,
        mesh: trimesh.Trimesh,
        T_cam_obj: torch.Tensor | np.ndarray,
        K: torch.Tensor | np.ndarray,
        light: Light | None = None,
        compute_depth: bool = True,
    ) -> RenderResult:
        """Render ``mesh`` from each pose.

        Args:
            mesh: a trimesh with vertex (or face) colours and normals, in object units.
            T_cam_obj: (N, 4, 4) or (4, 4) object-to-camera poses, OpenCV camera frame.
            K: (3, 3) OpenCV intrinsics in pixels.
            light: lighting (default :class:`Light`()).
            compute_depth: False skips the depth pass (about half the cost when the image is
                all that is needed); depth is then None and mask is ``alpha >= 128``.

        Returns:
            :class:`RenderResult` with rgba (N, H, W, 4) uint8, depth (N, H, W) float32 and
            mask (N, H, W) bool; without the N axis for a (4, 4) pose.
        """
        T = _as_numpy(T_cam_obj)
        single = T.ndim == 2
        T = T[None] if single else T
        if T.shape[1:] != (4, 4):
            raise ValueError(f"T_cam_obj must be (N, 4, 4) or (4, 4), got {T.shape}")
        K = _as_numpy(K)
        if K.shape != (3, 3):
            raise ValueError(f"K must be (3, 3), got {K.shape}")
        light = light or Light()
        self._ensure_context()
        # make this context current for the call (several Renderers may live in a process)
        with self._ctx:
            return self._render_current(mesh, T, K, light, compute_depth, single)

    def _render_current(self, mesh, T, K, light, compute_depth, single) -> RenderResult:
        ctx = self._ctx
        colour_vao, depth_vao = self._vertex_arrays(mesh)
        projection = opengl_projection(K, self.width, self.height, self.near, self.far)
        ss = self.supersample
        K_big = K.copy()
        K_big[:2, :2] *= ss
        K_big[:2, 2] = K[:2, 2] * ss + (ss - 1) / 2  # a block's centre is the pixel centre
        projection_big = opengl_projection(
            K_big, self.width * ss, self.height * ss, self.near, self.far
        )
        T_gl = opencv_to_opengl(torch.from_numpy(T)).numpy()  # (N, 4, 4)
        flip = np.array([1.0, -1.0, -1.0])  # OpenCV -> OpenGL camera axes
        light_dir = np.asarray(light.direction, dtype=np.float64)
        light_dir = light_dir / np.linalg.norm(light_dir)
        self._colour_prog["light_colour"].value = tuple(light.colour)
        self._colour_prog["ambient"].value = light.ambient
        self._colour_prog["diffuse"].value = light.diffuse
        self._colour_prog["specular"].value = light.specular
        self._colour_prog["shininess"].value = light.shininess

        n, H, W = len(T), self.height, self.width
        rgba = np.empty((n, H, W, 4), np.uint8)
        depth = np.empty((n, H, W), np.float32) if compute_depth else None
        ctx.enable(ctx.DEPTH_TEST)
        for i in range(n):
            mv = T_gl[i]
            # moderngl takes matrices column-major
            mv_bytes = mv.T.astype(np.float32).tobytes()
            d = light_dir if light.frame == "camera" else T[i, :3, :3] @ light_dir
            for prog in (self._colour_prog, self._depth_prog):
                prog["mv"].write(mv_bytes)
            self._colour_prog["mvp"].write((projection_big @ mv).T.astype(np.float32).tobytes())
            self._depth_prog["mvp"].write((projection @ mv).T.astype(np.float32).tobytes())
            self._colour_prog["light_direction"].value = tuple(d * flip)

            self._colour_fbo.use()
            self._colour_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
            colour_vao.render()
            if ss == 1:
                self._colour_fbo.read_into(rgba[i], components=4)
            else:
                self._colour_fbo.read_into(self._big, components=4)
                # integer-factor INTER_AREA is the exact ss x ss box average
                cv2.resize(self._big, (W, H), dst=rgba[i], interpolation=cv2.INTER_AREA)
            _unpremultiply(rgba[i])

            if compute_depth:
                self._depth_fbo.use()
                self._depth_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
                depth_vao.render()
                self._depth_fbo.read_into(depth[i], components=1, dtype="f4")
        mask = depth > 0 if compute_depth else rgba[..., 3] >= 128
        if single:
            return RenderResult(rgba[0], None if depth is None else depth[0], mask[0])
        return RenderResult(rgba, depth, mask)
