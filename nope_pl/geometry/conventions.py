"""Frame conventions shared by every module of nope_pl.

- Camera frame: OpenCV ("vision"): +x right, +y down, +z forward (into the scene).
- A pose is ``T_cam_obj``: a (4, 4) object-to-camera matrix acting on column vectors,
  ``x_cam = R_cam_obj @ x_obj + t_cam_obj``.
- Object frame: +z is "up". Benchmark cameras sit on the upper hemisphere (z >= 0) of a sphere
  around the object centre, look at the centre, and have no roll: the image "up" direction
  (-y of the camera) is the projection of the object's +z axis.
- Relative rotation: ``R_query_ref = R_query @ R_ref.T`` maps vectors expressed in the reference
  camera frame to the query camera frame. :func:`relative_rotation` is the only place this is
  defined; datasets, templates and metrics all call it.

OpenGL conventions (+y up, -z forward) appear only inside the renderer, via
:func:`opencv_to_opengl`.
"""

from __future__ import annotations

import math

import torch

__all__ = [
    "OBJECT_UP",
    "relative_rotation",
    "look_at",
    "camera_position_from_spherical",
    "spherical_from_direction",
    "camera_polar_deg",
    "sample_upper_hemisphere_poses",
    "make_T",
    "invert_T",
    "opencv_to_opengl",
]

#: Up axis of every object frame (the benchmark's hemisphere is ``z >= 0``).
OBJECT_UP = (0.0, 0.0, 1.0)

# When the viewing direction is (anti)parallel to the up axis the look-at roll is undefined;
# below this |forward x up| the fallback up vector is used instead.
_POLE_EPS = 1e-6
#: Fallback up vector at the poles (object +y): at the north pole the camera's +x is object +x.
POLE_FALLBACK_UP = (0.0, 1.0, 0.0)


def relative_rotation(R_query: torch.Tensor, R_ref: torch.Tensor) -> torch.Tensor:
    """Relative rotation reference camera -> query camera.

    Args:
        R_query: (..., 3, 3) object-to-query-camera rotation.
        R_ref: (..., 3, 3) object-to-reference-camera rotation (broadcastable with ``R_query``).

    Returns:
        (..., 3, 3) ``R_query_ref = R_query @ R_ref.T``, so that ``R_query = R_query_ref @ R_ref``.
    """
    return R_query @ R_ref.transpose(-1, -2)


def make_T(R: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """Stack a rotation (..., 3, 3) and translation (..., 3) into a (..., 4, 4) transform."""
    T = torch.zeros((*R.shape[:-2], 4, 4), dtype=R.dtype, device=R.device)
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def invert_T(T: torch.Tensor) -> torch.Tensor:
    """Inverse of a rigid transform (..., 4, 4) without a general matrix inverse."""
    R = T[..., :3, :3]
    t = T[..., :3, 3]
    R_inv = R.transpose(-1, -2)
    return make_T(R_inv, -(R_inv @ t.unsqueeze(-1)).squeeze(-1))


def look_at(
    camera_position: torch.Tensor,
    target: torch.Tensor | None = None,
    up: tuple[float, float, float] = OBJECT_UP,
) -> torch.Tensor:
    """OpenCV camera pose ``T_cam_obj`` looking from ``camera_position`` at ``target``, no roll.

    The camera's +z points at the target, its +x is ``forward x up`` (right in the image) and its
    +y is ``forward x right`` (down in the image). Where forward is parallel to ``up`` (the
    poles) the roll is undefined; :data:`POLE_FALLBACK_UP` is used there, so the result is
    always a proper rotation.

    Args:
        camera_position: (..., 3) camera centre in object coordinates.
        target: (..., 3) point looked at, default the object origin.
        up: world up vector in object coordinates.

    Returns:
        (..., 4, 4) ``T_cam_obj``.
    """
    C = camera_position
    if target is None:
        target = torch.zeros_like(C)
    forward = torch.nn.functional.normalize(target - C, dim=-1)
    up_t = torch.tensor(up, dtype=C.dtype, device=C.device).expand_as(forward)
    right = torch.linalg.cross(forward, up_t, dim=-1)
    at_pole = torch.linalg.vector_norm(right, dim=-1, keepdim=True) < _POLE_EPS
    fallback = torch.tensor(POLE_FALLBACK_UP, dtype=C.dtype, device=C.device).expand_as(forward)
    right = torch.where(at_pole, torch.linalg.cross(forward, fallback, dim=-1), right)
    right = torch.nn.functional.normalize(right, dim=-1)
    down = torch.linalg.cross(forward, right, dim=-1)
    R = torch.stack([right, down, forward], dim=-2)  # rows: camera axes in object coordinates
    t = -(R @ C.unsqueeze(-1)).squeeze(-1)
    return make_T(R, t)


def camera_position_from_spherical(
    azimuth_rad: torch.Tensor, polar_rad: torch.Tensor, distance: torch.Tensor | float
) -> torch.Tensor:
    """Camera centre (..., 3) from azimuth (about +z, from +x), polar angle (from +z), distance."""
    s = torch.sin(polar_rad)
    return torch.stack(
        [s * torch.cos(azimuth_rad), s * torch.sin(azimuth_rad), torch.cos(polar_rad)], dim=-1
    ) * torch.as_tensor(distance, dtype=polar_rad.dtype, device=polar_rad.device).unsqueeze(-1)


def spherical_from_direction(direction: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Azimuth and polar angle (radians) of direction vectors (..., 3); inverse of the above."""
    d = torch.nn.functional.normalize(direction, dim=-1)
    azimuth = torch.atan2(d[..., 1], d[..., 0])
    polar = torch.acos(d[..., 2].clamp(-1.0, 1.0))
    return azimuth, polar


def camera_polar_deg(R_cam_obj: torch.Tensor) -> torch.Tensor:
    """(...,) polar angle (degrees from the object's +z) of look-at cameras (..., 3, 3).

    The camera's forward axis in object coordinates is the third row of ``R_cam_obj``; a
    camera looking at the centre sits at minus that direction (90 = on the equator).
    """
    return torch.rad2deg(torch.acos((-R_cam_obj[..., 2, 2]).clamp(-1.0, 1.0)))


def sample_upper_hemisphere_poses(
    n: int, distance: float, generator: torch.Generator | None = None, dtype=torch.float64
) -> torch.Tensor:
    """The paper's benchmark cameras: azimuth ~ U(0, 2 pi), polar ~ U(0, pi / 2), no roll.

    Note the polar angle is uniform in angle (the paper's protocol), not uniform in area.

    Returns:
        (n, 4, 4) ``T_cam_obj`` looking at the object origin from ``distance``.
    """
    u = torch.rand((n, 2), generator=generator, dtype=dtype)
    azimuth = u[:, 0] * 2 * math.pi
    polar = u[:, 1] * (math.pi / 2)
    return look_at(camera_position_from_spherical(azimuth, polar, distance))


def opencv_to_opengl(T_cam_obj: torch.Tensor) -> torch.Tensor:
    """Object-to-camera transform in the OpenGL camera frame (+y up, -z forward)."""
    flip = torch.diag(torch.tensor([1.0, -1.0, -1.0, 1.0], dtype=T_cam_obj.dtype))
    return flip.to(T_cam_obj.device) @ T_cam_obj
