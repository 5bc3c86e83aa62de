"""Rotation parameterisations used by the models.

6D layout (Zhou et al. 2019, rows variant as in pytorch3d): the first two ROWS of the rotation
matrix, concatenated: ``[R00, R01, R02, R10, R11, R12]``. Decoding is Gram-Schmidt on those two
rows; the third row is their cross product, so decoding always gives a proper rotation.
"""

from __future__ import annotations

import torch
from kornia.geometry.conversions import axis_angle_to_rotation_matrix

__all__ = ["matrix_to_rotation_6d", "rotation_6d_to_matrix", "rotation_about_axis", "is_rotation"]


def matrix_to_rotation_6d(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotation -> (..., 6) first two rows, row-major."""
    return R[..., :2, :].reshape(*R.shape[:-2], 6)


def rotation_6d_to_matrix(d6: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3) proper rotation whose first two rows span the 6D input's rows."""
    a1, a2 = d6[..., :3], d6[..., 3:]
    b1 = torch.nn.functional.normalize(a1, dim=-1)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.linalg.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-2)


def rotation_about_axis(axis: torch.Tensor, angle_rad: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (..., 3, 3) by ``angle_rad`` (...,) about unit ``axis`` (..., 3)."""
    axis = torch.nn.functional.normalize(axis, dim=-1)
    axis_angle = axis * angle_rad.unsqueeze(-1)
    flat = axis_angle.reshape(-1, 3)
    return axis_angle_to_rotation_matrix(flat).reshape(*axis_angle.shape[:-1], 3, 3)


def is_rotation(R: torch.Tensor, atol: float = 1e-5) -> torch.Tensor:
    """(...,) bool: ``R @ R.T == I`` and ``det(R) == +1`` within ``atol``."""
    eye = torch.eye(3, dtype=R.dtype, device=R.device)
    orthogonal = (R @ R.transpose(-1, -2) - eye).abs().amax(dim=(-1, -2)) <= atol
    proper = (torch.linalg.det(R) - 1.0).abs() <= atol
    return orthogonal & proper


#: tolerance of :func:`pose_problem` on ``R R^T - I`` and ``det R - 1`` (float32 files)
POSE_ATOL = 1e-3


def pose_problem(M, atol: float = POSE_ATOL) -> str | None:
    """Why a pose matrix is unusable, or None: the one rule for every pose a user or a dataset
    gives (``--ref-pose`` files, ``poses.npz``).

    ``M`` is a 4x4 ``T_cam_obj`` or a 3x3 rotation (array-like). A usable pose has finite
    entries, a rotation block (``R R^T = I`` and ``det R = +1`` within ``atol``), and, for a 4x4,
    the bottom row ``[0, 0, 0, 1]``.
    """
    M = torch.as_tensor(M, dtype=torch.float64)
    if M.shape not in ((4, 4), (3, 3)):
        return f"expected a 4x4 T_cam_obj or a 3x3 rotation, got shape {tuple(M.shape)}"
    if not bool(torch.isfinite(M).all()):
        return "has non-finite entries (NaN or inf)"
    if not bool(is_rotation(M[:3, :3], atol=atol)):
        det = float(torch.linalg.det(M[:3, :3]))
        return f"the 3x3 block is not a rotation (R R^T != I or det != 1; det = {det:.3f})"
    if M.shape == (4, 4) and not torch.allclose(M[3], M.new_tensor([0.0, 0.0, 0.0, 1.0]), atol=atol):
        return f"the bottom row must be [0, 0, 0, 1], got {[round(float(x), 4) for x in M[3]]}"
    return None
