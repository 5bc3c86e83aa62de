"""Rotation errors as pure functions over batches of rotation matrices.

Conventions (see :mod:`nope_pl.geometry.conventions`): rotations are object-to-camera (OpenCV)
and the quantity NOPE predicts is ``R_query_ref = R_query @ R_ref.T``. Errors are in DEGREES,
in ``[0, 180]``; accuracies are in PERCENT, in ``[0, 100]``.

The geodesic angle is ``atan2(|v|, (tr(M) - 1) / 2)`` for ``M = R_a @ R_b.T``, with ``v`` the
axial vector of ``(M - M.T) / 2`` (``|v| = sin(angle)``). Unlike ``arccos`` of the trace
alone, this keeps full precision near 0 degrees (where ``cos`` is flat) and near 180 degrees
(where it is flat again), never sees an argument outside ``[-1, 1]``, and has finite gradients
everywhere (at exactly 0 or 180 degrees the gradient is the zero subgradient), so the same
function serves as the PIZZA baseline's geodesic loss.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import torch

from nope_pl.data.batch import SYMMETRY_KIND_CODES
from nope_pl.geometry.rotations import rotation_about_axis
from nope_pl.geometry.symmetry import Symmetry

__all__ = [
    "geodesic_error_rad",
    "geodesic_error_deg",
    "geodesic_loss",
    "pose_error_deg",
    "pose_error_deg_from_symmetry",
    "topk_errors",
    "median_error_deg",
    "accuracy_pct",
]

_NONE = SYMMETRY_KIND_CODES["none"]
_CONTINUOUS = SYMMETRY_KIND_CODES["continuous"]
_DISCRETE = SYMMETRY_KIND_CODES["discrete"]


def _safe_norm(v: torch.Tensor) -> torch.Tensor:
    """Euclidean norm over the last dim whose gradient at ``v = 0`` is 0 instead of NaN."""
    sq = (v * v).sum(-1)
    positive = sq > 0
    # double where: the sqrt never sees 0, so its backward never computes 0 * inf
    return torch.where(positive, torch.sqrt(torch.where(positive, sq, torch.ones_like(sq))), 0.0)


def _angle_between_rad(u: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """Angle (...,) in radians between vectors (..., 3), robust near 0 and pi."""
    return torch.atan2(_safe_norm(torch.linalg.cross(u, w, dim=-1)), (u * w).sum(-1))


def geodesic_error_rad(R_a: torch.Tensor, R_b: torch.Tensor) -> torch.Tensor:
    """Geodesic distance on SO(3): the rotation angle of ``R_a @ R_b.T``, in radians.

    Symmetric in its arguments and invariant under a common rotation on either side
    (``d(C R_a, C R_b) = d(R_a C, R_b C) = d(R_a, R_b)``). Differentiable with finite gradients.

    Args:
        R_a: (..., 3, 3) rotations.
        R_b: (..., 3, 3) rotations, broadcastable with ``R_a``.

    Returns:
        (...,) angle in ``[0, pi]``.
    """
    M = R_a @ R_b.transpose(-1, -2)
    cos = (M.diagonal(dim1=-2, dim2=-1).sum(-1) - 1.0) / 2.0
    axial = (
        torch.stack(
            [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
            dim=-1,
        )
        / 2.0
    )  # sin(angle) * unit axis
    return torch.atan2(_safe_norm(axial), cos)


def geodesic_error_deg(R_a: torch.Tensor, R_b: torch.Tensor) -> torch.Tensor:
    """:func:`geodesic_error_rad` in degrees: (..., 3, 3) x (..., 3, 3) -> (...,) in [0, 180]."""
    return torch.rad2deg(geodesic_error_rad(R_a, R_b))


def geodesic_loss(
    R_pred: torch.Tensor,
    R_gt: torch.Tensor,
    reduction: Literal["mean", "sum", "none"] = "mean",
) -> torch.Tensor:
    """Geodesic loss in RADIANS (the PIZZA baseline's training loss).

    Args:
        R_pred: (..., 3, 3) predicted rotations.
        R_gt: (..., 3, 3) target rotations.
        reduction: ``"mean"`` / ``"sum"`` over all elements, or ``"none"`` for (...,).
    """
    angle = geodesic_error_rad(R_pred, R_gt)
    if reduction == "mean":
        return angle.mean()
    if reduction == "sum":
        return angle.sum()
    if reduction == "none":
        return angle
    raise ValueError(f"reduction must be 'mean', 'sum' or 'none', got {reduction!r}")


def pose_error_deg(
    R_pred: torch.Tensor,
    R_gt: torch.Tensor,
    R_ref: torch.Tensor,
    symmetry_kind: torch.Tensor,
    symmetry_axis: torch.Tensor,
    symmetry_order: torch.Tensor,
) -> torch.Tensor:
    """Symmetry-aware error of predicted relative rotations, in degrees.

    Derivation. Let ``R_q``, ``R_r`` be the object-to-camera rotations of query and reference,
    so ``R_gt = R_q @ R_r.T``. An object symmetry ``S`` (a rotation in the OBJECT frame that
    leaves the object unchanged) makes ``R_q @ S`` an equally valid query pose, hence

        ``R_gt' = R_q @ S @ R_r.T = R_gt @ (R_r @ S @ R_r.T)``

    is an equally valid answer: the symmetry acts on the right, conjugated into the reference
    camera frame. (A symmetry applied to the reference instead gives the same set.)

    - ``none``: the geodesic error ``d(R_pred, R_gt)``.
    - ``discrete`` of order n about object axis ``a``: ``min_k d(R_pred, R_gt @ R_r @ S_k @ R_r.T)``
      with ``S_k`` the rotation by ``2 pi k / n`` about ``a``, ``k = 0 .. n-1``. At most
      ``180 / n`` degrees of it can come from a rotation about the axis.
    - ``continuous`` about ``a`` (the paper's bottle): the minimum over all angles has a closed
      form. With ``a_ref = R_r @ a`` (the axis seen by the reference camera), every
      ``R_gt'`` maps ``a_ref`` to ``R_gt @ a_ref`` (the axis seen by the query camera), and the
      smallest rotation doing that from ``R_pred @ a_ref`` is the angle between the two:

        ``error = angle(R_pred @ a_ref, R_gt @ a_ref)``.

      The axis is signed (a bottle is not symmetric upside down). For look-at cameras with no
      roll and ``a`` = object up, this is the difference of the cameras' elevations.

    The axis need not be unit length; it is normalised here (a zero axis is only valid for
    kind ``none``).

    Args:
        R_pred: (B, 3, 3) predicted ``R_query_ref``, or (B, K, 3, 3) for K candidates.
        R_gt: (B, 3, 3) true ``R_query_ref``.
        R_ref: (B, 3, 3) object-to-reference-camera rotation.
        symmetry_kind: (B,) long, codes of :data:`nope_pl.data.batch.SYMMETRY_KIND_CODES`.
        symmetry_axis: (B, 3) symmetry axis in the object frame.
        symmetry_order: (B,) long, n of a discrete symmetry (ignored for other kinds).

    Returns:
        (B,) or (B, K) error in degrees, in ``[0, 180]``.
    """
    if R_pred.dim() not in (3, 4) or R_pred.shape[-2:] != (3, 3):
        raise ValueError(f"R_pred must be (B, 3, 3) or (B, K, 3, 3), got {tuple(R_pred.shape)}")
    B = R_pred.shape[0]
    for name, t, shape in (
        ("R_gt", R_gt, (B, 3, 3)),
        ("R_ref", R_ref, (B, 3, 3)),
        ("symmetry_kind", symmetry_kind, (B,)),
        ("symmetry_axis", symmetry_axis, (B, 3)),
        ("symmetry_order", symmetry_order, (B,)),
    ):
        if tuple(t.shape) != shape:
            raise ValueError(f"{name} must have shape {shape}, got {tuple(t.shape)}")
    known = (symmetry_kind == _NONE) | (symmetry_kind == _CONTINUOUS) | (symmetry_kind == _DISCRETE)
    if not bool(known.all()):
        raise ValueError(f"symmetry_kind must hold codes {SYMMETRY_KIND_CODES}")
    topk = R_pred.dim() == 4
    K = R_pred.shape[1] if topk else 1
    R_pred_k = R_pred if topk else R_pred.unsqueeze(1)  # (B, K, 3, 3)
    axis_obj = torch.nn.functional.normalize(symmetry_axis.to(R_pred.dtype), dim=-1)  # (B, 3)
    # a zero axis (allowed where the kind is "none") has no direction; use object +z there so
    # the continuous branch, computed for every sample, never evaluates atan2(0, 0)
    up = torch.tensor([0.0, 0.0, 1.0], dtype=axis_obj.dtype, device=axis_obj.device)
    axis_obj = torch.where(axis_obj.abs().sum(-1, keepdim=True) > 0, axis_obj, up)
    if B == 0:
        return R_pred.new_zeros(R_pred.shape[:-2])

    # none / discrete: minimum over the group {S_k}; "none" is the group of order 1.
    discrete = symmetry_kind == _DISCRETE
    order = torch.where(discrete, symmetry_order, torch.ones_like(symmetry_order))  # (B,)
    if bool((order < 1).any()):
        raise ValueError("a discrete symmetry needs symmetry_order >= 1")
    n_max = int(order.max())
    k = torch.arange(n_max, device=R_pred.device)  # (n,)
    angle_rad = 2 * math.pi * k.to(R_pred.dtype) / order.unsqueeze(-1).to(R_pred.dtype)  # (B, n)
    S = rotation_about_axis(axis_obj.unsqueeze(1).expand(B, n_max, 3), angle_rad)  # (B, n, 3, 3)
    R_ref_n = R_ref.unsqueeze(1)  # (B, 1, 3, 3)
    R_gt_equiv = R_gt.unsqueeze(1) @ R_ref_n @ S @ R_ref_n.transpose(-1, -2)  # (B, n, 3, 3)
    group_err = geodesic_error_deg(R_pred_k.unsqueeze(2), R_gt_equiv.unsqueeze(1))  # (B, K, n)
    valid = (k < order.unsqueeze(-1)).unsqueeze(1)  # (B, 1, n)
    group_err = torch.where(valid, group_err, torch.inf).amin(dim=-1)  # (B, K)

    # continuous: angle between the axis as predicted and as seen in the query camera.
    axis_ref = (R_ref @ axis_obj.unsqueeze(-1)).squeeze(-1)  # (B, 3) reference camera frame
    axis_pred = (R_pred_k @ axis_ref[:, None, :, None]).squeeze(-1)  # (B, K, 3) query frame
    axis_gt = (R_gt @ axis_ref.unsqueeze(-1)).squeeze(-1)  # (B, 3) query frame
    axis_err = torch.rad2deg(_angle_between_rad(axis_pred, axis_gt.unsqueeze(1).expand(B, K, 3)))

    error = torch.where((symmetry_kind == _CONTINUOUS).unsqueeze(-1), axis_err, group_err)
    return error if topk else error.squeeze(1)


def pose_error_deg_from_symmetry(
    R_pred: torch.Tensor, R_gt: torch.Tensor, R_ref: torch.Tensor, symmetry: Symmetry
) -> torch.Tensor:
    """:func:`pose_error_deg` with one :class:`~nope_pl.geometry.symmetry.Symmetry` for the batch.

    Args:
        R_pred: (B, 3, 3) or (B, K, 3, 3) predicted ``R_query_ref``.
        R_gt: (B, 3, 3) true ``R_query_ref``.
        R_ref: (B, 3, 3) object-to-reference-camera rotation.
        symmetry: the object's symmetry, shared by all B samples.

    Returns:
        (B,) or (B, K) error in degrees.
    """
    B, device = R_pred.shape[0], R_pred.device
    kind = torch.full((B,), SYMMETRY_KIND_CODES[symmetry.kind], dtype=torch.long, device=device)
    axis = torch.tensor(symmetry.axis, dtype=R_pred.dtype, device=device).expand(B, 3)
    order = torch.full((B,), symmetry.order, dtype=torch.long, device=device)
    return pose_error_deg(R_pred, R_gt, R_ref, kind, axis, order)


def topk_errors(errors_deg: torch.Tensor, ks: Sequence[int] = (1, 3, 5)) -> dict[int, torch.Tensor]:
    """Best-of-k errors: for each k, the smallest error among the first k candidates.

    Candidates must be ordered best score first (as retrieval returns them), so top-1 is the
    first candidate's error, not the smallest one.

    Args:
        errors_deg: (B, K) errors of K ranked candidates, in degrees.
        ks: the k values, each in ``1 .. K``.

    Returns:
        ``{k: (B,) error in degrees}`` in the order of ``ks``.
    """
    if errors_deg.dim() != 2:
        raise ValueError(f"errors_deg must be (B, K), got {tuple(errors_deg.shape)}")
    K = errors_deg.shape[1]
    for k in ks:
        if not 1 <= k <= K:
            raise ValueError(f"top-{k} requested but only K={K} candidates are given")
    running_min = torch.cummin(errors_deg, dim=1).values  # (B, K)
    return {k: running_min[:, k - 1] for k in ks}


def median_error_deg(errors_deg: torch.Tensor) -> torch.Tensor:
    """Median of (N,) errors: the MEAN OF THE TWO MIDDLE values for even N (as ``numpy.median``).

    Note ``torch.median`` returns the lower of the two instead. NaN for N = 0.
    """
    n = errors_deg.numel()
    if n == 0:
        return torch.tensor(float("nan"), dtype=errors_deg.dtype, device=errors_deg.device)
    s = torch.sort(errors_deg.reshape(-1)).values
    return (s[(n - 1) // 2] + s[n // 2]) / 2


def accuracy_pct(errors_deg: torch.Tensor, threshold_deg: float) -> torch.Tensor:
    """Percentage of (N,) errors ``<= threshold_deg`` (inclusive), in [0, 100]. NaN for N = 0.

    Returned in float64 (``100 * count / N`` rounded once), whatever the input dtype.
    """
    n = errors_deg.numel()
    if n == 0:
        return torch.tensor(float("nan"), dtype=torch.float64, device=errors_deg.device)
    return (errors_deg <= threshold_deg).sum(dtype=torch.float64) * 100.0 / n
