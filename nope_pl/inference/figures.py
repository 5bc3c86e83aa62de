"""``pose.png``: the inputs and the pose distribution on the viewpoint sphere (paper, Figure 1)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from torch import Tensor

from nope_pl.atomic import atomic_savefig
from nope_pl.inference.result import PoseResult
from nope_pl.viz import plot_pose_distribution, save_pose_figure

__all__ = ["save_result_figure"]


def save_result_figure(
    path: str | Path,
    result: PoseResult,
    query_image: Tensor,
    ref_image: Tensor | None = None,
    best_template_image: Tensor | None = None,
    title: str | None = None,
    dpi: int = 110,
) -> Path:
    """Write reference | query | distribution (sphere, top view) for one result.

    The prediction is the red star, the ground truth (when ``result.compare`` was called) the
    green ring, the reference camera (known, assumed or estimated) the white triangle, the
    distinct alternatives (``result.distinct_hypotheses[1:]``) numbered orange diamonds. Without a
    reference image (CAD templates alone) the left panel shows ``best_template_image``, the
    render at the predicted pose, if given.
    """
    gt = result.ground_truth
    gt_idx = None if gt is None else gt.template_idx
    error = None if gt is None else gt.error_deg
    alternatives = result.distinct_hypotheses[1:].tolist()  # numbered orange diamonds
    if ref_image is not None:
        return save_pose_figure(
            path,
            ref_image,
            query_image,
            result.directions,
            result.prob,
            result.pred_idx,
            gt_idx,
            title,
            ref_direction=result.ref_direction,
            error_deg=error,
            dpi=dpi,
            alternatives=alternatives,
            confidence=result.confidence,
        )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images = [(query_image, "query")]
    if best_template_image is not None:
        images.append((best_template_image, "CAD template at prediction"))
    fig = Figure(figsize=(4.2 * (len(images) + 2), 4.6))
    FigureCanvasAgg(fig)
    n = len(images) + 2
    for i, (image, label) in enumerate(images):
        ax = fig.add_subplot(1, n, i + 1)
        ax.imshow(image.detach().cpu().permute(1, 2, 0).clamp(0, 1).numpy())
        ax.set_title(label, fontsize=11)
        ax.set_xticks([])
        ax.set_yticks([])
    caption = f"p(top-1) = {float(result.prob[result.pred_idx]):.3f}, N = {result.num_templates}"
    if error is not None:
        caption += f"\nerror {error:.1f}°"
    sphere = fig.add_subplot(1, n, len(images) + 1, projection="3d")
    plot_pose_distribution(
        sphere,
        result.directions,
        result.prob,
        result.pred_idx,
        gt_idx,
        ref_direction=result.ref_direction,
        colorbar=False,
        title=f"pose distribution\n{caption}",
        alternatives=alternatives,
    )
    top = fig.add_subplot(1, n, len(images) + 2, projection="polar")
    plot_pose_distribution(
        top,
        result.directions,
        result.prob,
        result.pred_idx,
        gt_idx,
        ref_direction=result.ref_direction,
        title="top view (rings: elevation)",
        alternatives=alternatives,
    )
    if title:
        fig.suptitle(title, fontsize=12)
    fig.subplots_adjust(left=0.02, right=0.97, top=0.80 if title else 0.86, bottom=0.1)
    return atomic_savefig(fig, path, dpi=dpi)
