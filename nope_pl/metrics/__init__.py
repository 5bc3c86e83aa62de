"""Pose metrics: geodesic errors with object symmetries (functional) and torchmetrics wrappers."""

from nope_pl.metrics.functional import (
    accuracy_pct,
    geodesic_error_deg,
    geodesic_error_rad,
    geodesic_loss,
    median_error_deg,
    pose_error_deg,
    pose_error_deg_from_symmetry,
    topk_errors,
)
from nope_pl.metrics.pose_metrics import ErrorStats, PoseErrorMetric, PoseErrorResult

__all__ = [
    "ErrorStats",
    "PoseErrorMetric",
    "PoseErrorResult",
    "accuracy_pct",
    "geodesic_error_deg",
    "geodesic_error_rad",
    "geodesic_loss",
    "median_error_deg",
    "pose_error_deg",
    "pose_error_deg_from_symmetry",
    "topk_errors",
]
