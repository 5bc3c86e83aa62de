"""The BOP challenge's pose errors (Hodan et al., "BOP: Benchmark for 6D Object Pose
Estimation", ECCV 2018 and the BOP 2019-2023 evaluation), written from their definitions.

Poses are ``(R, t)``, object -> camera, model points and translations in millimetres (BOP
units). Symmetries are lists of ``(R_s, t_s)`` transforms of the object frame that leave the
model's appearance unchanged (identity included); :func:`symmetry_transforms` makes them from a
``models_info.json`` entry.

- **MSSD** (maximum symmetry-aware surface distance, mm):
  ``min_S max_x || (R x + t) - (R_gt (R_s x + t_s) + t_gt) ||``.
- **MSPD** (maximum symmetry-aware projection distance, px): the same with the points projected
  by the intrinsics ``K``.
- **VSD** (visible surface discrepancy, in [0, 1]) from three depth maps: the estimate's and the
  ground truth's model renders and the test image's. Visible pixels: where the render has depth
  and is not behind the scene by more than ``delta``; a pixel counts as right where both are
  visible and their depths differ by less than ``tau``; the error is the share of the union of
  visible pixels that is not right.
A pose is correct for VSD / MSSD / MSPD when the error is below the threshold (the paper's
T-LESS protocol: VSD with delta 15 mm, tau 20 mm, threshold 0.3, targets visible >= 10 %).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "Pose",
    "mspd",
    "mssd",
    "symmetry_transforms",
    "to_project_symmetry",
    "vsd",
]

Pose = tuple[np.ndarray, np.ndarray]  # R (3, 3), t (3,) in mm
_IDENTITY: Pose = (np.eye(3), np.zeros(3))


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    x, y, z = axis
    c, s, C = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def symmetry_transforms(model_info: dict, max_sym_disc_step: float = 0.01) -> list[Pose]:
    """The object's symmetry transforms from a BOP ``models_info.json`` entry, identity first.

    ``symmetries_discrete``: flattened 4x4 matrices (translation in mm). ``symmetries_continuous``:
    ``{"axis", "offset"}``, sampled so that a point at the model's radius moves at most
    ``max_sym_disc_step`` of the diameter between samples (the BOP toolkit's rule:
    ``ceil(pi / max_sym_disc_step)`` rotations). Discrete and continuous ones combine.
    """
    discrete: list[Pose] = [_IDENTITY]
    for flat in model_info.get("symmetries_discrete", []) or []:
        m = np.asarray(flat, float).reshape(4, 4)
        discrete.append((m[:3, :3], m[:3, 3]))
    continuous: list[Pose] = [_IDENTITY]
    for sym in model_info.get("symmetries_continuous", []) or []:
        axis = np.asarray(sym["axis"], float)
        offset = np.asarray(sym.get("offset", (0, 0, 0)), float)
        steps = int(math.ceil(math.pi / max_sym_disc_step))
        continuous = []
        for i in range(steps):
            R = _axis_angle(axis, 2 * math.pi * i / steps)
            continuous.append((R, -R @ offset + offset))  # rotation about the axis through offset
    out: list[Pose] = []
    for Rc, tc in continuous:
        for Rd, td in discrete:
            out.append((Rc @ Rd, Rc @ td + tc))
    return out


def to_project_symmetry(model_info: dict, atol: float = 1e-3):
    """The project's :class:`~nope_pl.geometry.Symmetry` record for a BOP model, when it has one.

    Continuous about one axis -> ``continuous``; discrete rotations all about one axis with
    ``n - 1`` non-identity elements -> ``discrete`` of order ``n``; none -> ``none``. A symmetry
    group the record cannot express (several axes, e.g. a box's 180-degree flips about two axes)
    returns None: the geodesic error then needs the transforms themselves (:func:`mssd` style).
    """
    from nope_pl.geometry import Symmetry

    cont = model_info.get("symmetries_continuous") or []
    disc = model_info.get("symmetries_discrete") or []
    if cont:
        if len(cont) == 1 and not disc:
            axis = np.asarray(cont[0]["axis"], float)
            axis = axis / np.linalg.norm(axis)
            return Symmetry("continuous", tuple(float(a) for a in axis))
        return None
    if not disc:
        return Symmetry()
    axes = []
    for flat in disc:
        R = np.asarray(flat, float).reshape(4, 4)[:3, :3]
        w, v = np.linalg.eig(R)
        k = int(np.argmin(np.abs(w - 1)))
        axis = np.real(v[:, k])
        axes.append(axis / np.linalg.norm(axis))
    ref = axes[0]
    if all(min(np.linalg.norm(a - ref), np.linalg.norm(a + ref)) < atol for a in axes):
        return Symmetry("discrete", tuple(float(a) for a in ref), order=len(disc) + 1)
    return None


def _transform(points: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    return points @ np.asarray(R, float).T + np.asarray(t, float).reshape(1, 3)


def mssd(est: Pose, gt: Pose, points: np.ndarray, symmetries: Sequence[Pose] = (_IDENTITY,)) -> float:
    """Maximum symmetry-aware surface distance (mm) over the model ``points`` (N, 3)."""
    pe = _transform(points, *est)
    best = math.inf
    for Rs, ts in symmetries:
        R = gt[0] @ Rs
        t = gt[0] @ ts + gt[1]
        best = min(best, float(np.linalg.norm(pe - _transform(points, R, t), axis=1).max()))
    return best


def _project(points_cam: np.ndarray, K: np.ndarray) -> np.ndarray:
    uvw = points_cam @ np.asarray(K, float).T
    return uvw[:, :2] / uvw[:, 2:3]


def mspd(est: Pose, gt: Pose, points: np.ndarray, K: np.ndarray,
         symmetries: Sequence[Pose] = (_IDENTITY,)) -> float:
    """Maximum symmetry-aware projection distance (pixels)."""
    pe = _project(_transform(points, *est), K)
    best = math.inf
    for Rs, ts in symmetries:
        R = gt[0] @ Rs
        t = gt[0] @ ts + gt[1]
        pg = _project(_transform(points, R, t), K)
        best = min(best, float(np.linalg.norm(pe - pg, axis=1).max()))
    return best


def vsd(depth_est: np.ndarray, depth_gt: np.ndarray, depth_test: np.ndarray,
        delta: float = 15.0, taus: Sequence[float] = (20.0,)) -> list[float]:
    """Visible surface discrepancy for each ``tau`` (one value per tau, in [0, 1]).

    Args:
        depth_est / depth_gt: (H, W) depth of the model rendered at the estimated / true pose
            (mm; 0 where the model is not).
        depth_test: (H, W) depth of the test image (mm; 0 where unknown).
        delta: tolerance of the visibility test (mm).
        taus: misalignment tolerances (mm); BOP 2019+ averages over several, the paper uses 20.
    """
    depth_est, depth_gt, depth_test = (np.asarray(d, float) for d in (depth_est, depth_gt, depth_test))
    if not depth_est.shape == depth_gt.shape == depth_test.shape:
        raise ValueError(f"depth maps differ in size: {depth_est.shape}, {depth_gt.shape}, {depth_test.shape}")

    def visible(depth: np.ndarray) -> np.ndarray:
        known = depth_test > 0
        return (depth > 0) & (~known | (depth - depth_test <= delta))

    v_est, v_gt = visible(depth_est), visible(depth_gt)
    union = v_est | v_gt
    n = int(union.sum())
    if n == 0:
        return [1.0 for _ in taus]  # nothing visible of either: no evidence of a match
    both = v_est & v_gt
    diff = np.abs(depth_est - depth_gt)
    return [1.0 - float((both & (diff < tau)).sum()) / n for tau in taus]
