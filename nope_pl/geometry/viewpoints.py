"""Template viewpoints: icosphere grids of camera directions and their rotations.

Levels follow the paper's numbering: level ``L`` is an icosahedron subdivided ``L + 1`` times,
giving ``10 * 4**(L+1) + 2`` directions on the full sphere:

======  ===========  =================================
level   full sphere  upper hemisphere (``z >= -1e-6``)
======  ===========  =================================
0       42           25
1       162          89
2       642          337   (the paper's "~342", ~8 deg apart)
3       2562         1313
======  ===========  =================================

Equator rule: the subdivided icosahedron has vertices exactly on the equator (z = 0); they are
KEPT in the upper hemisphere (closed hemisphere, tolerance :data:`EQUATOR_TOL`), because
benchmark cameras with polar angle pi/2 are valid views.

A template is a look-at camera (:func:`nope_pl.geometry.conventions.look_at`, no roll) placed
at an icosphere direction. Its rotation relative to a reference is, as everywhere,
``relative_rotation(R_template, R_ref)``.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Literal

import numpy as np
import torch

from nope_pl.geometry.conventions import (
    camera_position_from_spherical,
    look_at,
    relative_rotation,
)

__all__ = [
    "EQUATOR_TOL",
    "Hemisphere",
    "icosphere_directions",
    "viewpoint_directions",
    "template_poses",
    "template_rotations",
    "benchmark_template_rotations",
    "reference_frame_template_rotations",
    "assumed_reference_rotation",
    "nearest_neighbour_spacing_deg",
]

EQUATOR_TOL = 1e-6
Hemisphere = Literal["upper", "full"]


@lru_cache(maxsize=8)
def _icosphere_numpy(level: int) -> np.ndarray:
    import trimesh

    if not 0 <= level <= 4:
        raise ValueError(f"icosphere level must be in 0..4, got {level}")
    vertices = np.asarray(trimesh.creation.icosphere(subdivisions=level + 1).vertices)
    return vertices / np.linalg.norm(vertices, axis=1, keepdims=True)


def icosphere_directions(level: int, dtype=torch.float32) -> torch.Tensor:
    """(V, 3) unit directions of the level-``level`` icosphere (paper numbering), full sphere."""
    return torch.as_tensor(_icosphere_numpy(level), dtype=dtype).clone()


def viewpoint_directions(
    level: int, hemisphere: Hemisphere = "upper", dtype=torch.float32
) -> torch.Tensor:
    """(N, 3) camera directions (object centre -> camera), optionally upper hemisphere only."""
    d = icosphere_directions(level, dtype=torch.float64)
    if hemisphere == "upper":
        d = d[d[:, 2] >= -EQUATOR_TOL]
    elif hemisphere != "full":
        raise ValueError(f"hemisphere must be 'upper' or 'full', got {hemisphere!r}")
    return d.to(dtype)


def template_poses(
    level: int, hemisphere: Hemisphere = "upper", distance: float = 1.0, dtype=torch.float32
) -> torch.Tensor:
    """(N, 4, 4) ``T_cam_obj`` of look-at template cameras at ``distance`` from the centre."""
    d = viewpoint_directions(level, hemisphere, dtype=torch.float64)
    return look_at(d * distance).to(dtype)


def template_rotations(
    level: int, hemisphere: Hemisphere = "upper", dtype=torch.float32
) -> torch.Tensor:
    """(N, 3, 3) object-to-template-camera rotations."""
    return template_poses(level, hemisphere, dtype=dtype)[:, :3, :3]


def benchmark_template_rotations(
    R_ref: torch.Tensor, level: int = 2, hemisphere: Hemisphere = "upper"
) -> torch.Tensor:
    """Templates relative to a reference of KNOWN pose (the paper's benchmark protocol).

    Args:
        R_ref: (B, 3, 3) or (3, 3) object-to-reference-camera rotation.

    Returns:
        (B, N, 3, 3) or (N, 3, 3) ``R_template @ R_ref.T``.
    """
    R_t = template_rotations(level, hemisphere, dtype=R_ref.dtype).to(R_ref.device)
    if R_ref.dim() == 2:
        return relative_rotation(R_t, R_ref)
    return relative_rotation(R_t.unsqueeze(0), R_ref.unsqueeze(1))


def assumed_reference_rotation(polar_deg: float = 90.0, dtype=torch.float32) -> torch.Tensor:
    """(3, 3) reference camera rotation assumed when its pose is unknown.

    The reference is placed at azimuth 0 and the given polar angle (angle from the object's up
    axis; 90 = on the equator, i.e. elevation 0), looking at the centre, no roll: the object's
    up axis is assumed to be the reference image's up.
    """
    position = camera_position_from_spherical(
        torch.tensor(0.0, dtype=torch.float64),
        torch.tensor(math.radians(polar_deg), dtype=torch.float64),
        1.0,
    )
    return look_at(position)[:3, :3].to(dtype)


def reference_frame_template_rotations(
    level: int = 2, ref_polar_deg: float | None = None, dtype=torch.float32
) -> torch.Tensor:
    """Templates defined from the reference camera alone (a user's photo has no known pose).

    Without a hint, the reference is assumed on the equator and templates cover the FULL
    icosphere of viewing directions, upright w.r.t. the reference image. With the hint
    ``ref_polar_deg`` (the reference's polar angle from the object's up axis, 90 - elevation),
    the reference is placed there and templates cover the upper hemisphere only, which restores
    the benchmark's template set up to a rotation about the up axis.

    Returns:
        (N, 3, 3) candidate ``R_query_ref``.
    """
    hemisphere: Hemisphere = "full" if ref_polar_deg is None else "upper"
    R_ref = assumed_reference_rotation(90.0 if ref_polar_deg is None else ref_polar_deg, dtype)
    return relative_rotation(template_rotations(level, hemisphere, dtype=dtype), R_ref)


def nearest_neighbour_spacing_deg(directions: torch.Tensor) -> torch.Tensor:
    """(N,) angle in degrees from each unit direction (N, 3) to its nearest other direction."""
    cos = (directions @ directions.T).clamp(-1.0, 1.0)
    cos.fill_diagonal_(-2.0)
    return torch.rad2deg(torch.acos(cos.amax(dim=1).clamp(-1.0, 1.0)))
