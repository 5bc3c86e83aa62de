"""Visual check for objects whose mesh is known: the object rendered at the predicted pose.

Next to the query go the mesh rendered at the predicted absolute rotation (``R_query``:
the CAD prediction, or NOPE's ``R_query_ref @ R_ref`` with the reference pose known), an
overlay of the two, and the render at the true pose when that is known. Renders are prepared
like the query (crop around the silhouette, same margin, same size), so a correct prediction
lines up with the query pixel for pixel up to the template spacing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from torch import Tensor

from nope_pl.atomic import atomic_savefig
from nope_pl.inference.cad import render_at_rotation
from nope_pl.inference.images import DEFAULT_MARGIN, PreparedImage
from nope_pl.metrics.functional import geodesic_error_deg

__all__ = ["render_at_prediction", "save_visual_check"]


def render_at_prediction(
    mesh, R_query: Tensor, image_size: int, margin: float | None = DEFAULT_MARGIN
) -> PreparedImage:
    """The mesh seen from the predicted query camera: rotation (3, 3) object -> camera."""
    return render_at_rotation(mesh, R_query, image_size, margin)


def _hwc(image: Tensor) -> np.ndarray:
    return image.detach().cpu().permute(1, 2, 0).clamp(0, 1).numpy()


def save_visual_check(
    path: str | Path,
    query: PreparedImage | Tensor,
    mesh,
    R_query_pred: Tensor,
    R_query_true: Tensor | None = None,
    title: str | None = None,
    margin: float | None = DEFAULT_MARGIN,
    dpi: int = 110,
) -> Path:
    """Write a PNG: query | render at the prediction | overlay (| render at the truth).

    Args:
        path: output PNG (parents are created).
        query: the prepared query (or its (3, S, S) image).
        mesh: the object's mesh, in the frame of the rotations.
        R_query_pred: (3, 3) predicted object -> query camera rotation.
        R_query_true: (3, 3) true rotation, if known (adds a panel and the error).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    q = query.image if isinstance(query, PreparedImage) else query
    S = q.shape[-1]
    pred = render_at_prediction(mesh, R_query_pred, S, margin).image
    panels = [(q, "query"), (pred, "render at prediction"), (0.5 * q + 0.5 * pred, "overlay")]
    if R_query_true is not None:
        true = render_at_prediction(mesh, R_query_true, S, margin).image
        error = float(geodesic_error_deg(R_query_pred.double(), R_query_true.double()))
        panels.append((true, f"render at ground truth\n(error {error:.1f}°)"))
    fig = Figure(figsize=(3.0 * len(panels), 3.4))
    FigureCanvasAgg(fig)
    for i, (image, label) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), i + 1)
        ax.imshow(_hwc(torch.as_tensor(image)), interpolation="nearest")
        ax.set_title(label, fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=dpi)
