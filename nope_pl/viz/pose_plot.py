"""The pose distribution drawn on the viewpoint sphere (the paper's Figure 1), with matplotlib.

Every template is a point at its camera direction (object centre -> camera), coloured and sized
by its probability; the prediction (top-1) is a red star, the ground truth, when known, a green
ring, the distinct alternatives (``pose.json`` "distinct", 2nd, 3rd ...), when given, numbered
orange diamonds. Two views of the same distribution:

- a 3D sphere (``Axes3D``), the object's up axis (+z) pointing up;
- a top view (polar axes): angle = azimuth about +z, radius = polar angle from +z, so the
  centre is the view from straight above and the outer ring the equator (elevation 0); for a
  full-sphere template set the radius goes on to 180 degrees (straight below).

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas, never through
``pyplot``, so nothing here touches global matplotlib state.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.projections.polar import PolarAxes
from mpl_toolkits.mplot3d import Axes3D

from nope_pl.atomic import atomic_savefig

__all__ = ["plot_pose_distribution", "save_pose_figure"]

_PRED_STYLE = dict(marker="*", s=260, c="red", edgecolors="black", linewidths=0.8, zorder=5)
_GT_STYLE = dict(
    marker="o", s=230, facecolors="none", edgecolors="limegreen", linewidths=2.5, zorder=6
)
_REF_STYLE = dict(marker="^", s=120, c="white", edgecolors="black", linewidths=1.2, zorder=4)
_ALT_STYLE = dict(marker="D", s=60, c="orange", edgecolors="black", linewidths=0.8, zorder=5)


def _numpy(x) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        x = x.detach().float().cpu().numpy()
    return np.asarray(x, dtype=np.float64)


def _marker_sizes(prob: np.ndarray, min_size: float, max_size: float) -> np.ndarray:
    return min_size + (max_size - min_size) * prob / max(prob.max(), 1e-12)


def _plot_sphere(ax, d, prob, pred_idx, gt_idx, ref_dir, cmap, elev, azim, min_size, max_size):
    order = np.argsort(prob)  # likely templates drawn last, on top
    upper_only = d[:, 2].min() > -0.1
    ax.computed_zorder = False  # draw in call order, so the markers stay on top
    # Faint reference lines: equator and four meridians (upper halves for an upper hemisphere).
    t = np.linspace(0, 2 * np.pi, 121)
    m = np.linspace(0, np.pi, 61) if upper_only else t
    ax.plot(np.cos(t), np.sin(t), 0 * t, color="0.7", lw=0.8, zorder=0)
    for az in np.arange(4) * np.pi / 4:
        ax.plot(
            np.cos(m) * np.cos(az),
            np.cos(m) * np.sin(az),
            np.sin(m),
            color="0.85",
            lw=0.6,
            zorder=0,
        )
    ax.plot([0, 0], [0, 0], [0, 1.25], color="0.4", lw=1.0, zorder=0)
    ax.text(0, 0, 1.32, "+z (up)", color="0.3", fontsize=8, ha="center")
    # Templates on the far side of the sphere are drawn first, faded.
    e, a = np.radians(elev), np.radians(azim)
    toward_viewer = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    back = d[order] @ toward_viewer < 0
    for side, alpha in ((back, 0.3), (~back, 1.0)):
        idx = order[side]
        sc = ax.scatter(
            *d[idx].T,
            c=prob[idx],
            cmap=cmap,
            vmin=0.0,
            vmax=prob.max(),
            s=_marker_sizes(prob[idx], min_size, max_size),
            depthshade=False,
            edgecolors="none",
            alpha=alpha,
            zorder=1,
        )
    if ref_dir is not None:
        ax.scatter(*ref_dir, **_REF_STYLE)
    ax.scatter(*d[pred_idx], **_PRED_STYLE)
    if gt_idx is not None:
        ax.scatter(*d[gt_idx], **_GT_STYLE)
    z_low = -0.1 if upper_only else -1.0
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.set_zlim(z_low, 1.3)
    ax.set_box_aspect((2, 2, 1.3 - z_low), zoom=1.35)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    return sc


def _scatter_2d(ax, xy, d, prob, pred_idx, gt_idx, ref_dir, cmap, min_size, max_size):
    """The templates' probabilities at ``xy(directions) -> (x, y)``, most probable on top,
    with the reference, predicted and true directions marked the same way in every panel."""
    x, y = xy(d)
    order = np.argsort(prob)
    sc = ax.scatter(
        x[order],
        y[order],
        c=prob[order],
        cmap=cmap,
        vmin=0.0,
        vmax=prob.max(),
        s=_marker_sizes(prob[order], min_size, max_size) * 0.7,
        edgecolors="none",
    )
    if ref_dir is not None:
        ax.scatter(*xy((ref_dir / np.linalg.norm(ref_dir))[None]), **_REF_STYLE)
    ax.scatter(x[pred_idx], y[pred_idx], **_PRED_STYLE)
    if gt_idx is not None:
        ax.scatter(x[gt_idx], y[gt_idx], **_GT_STYLE)
    return sc


def _azimuth_polar(d):
    """(azimuth in radians, angle from +z in degrees): the top view's polar coordinates."""
    return np.arctan2(d[:, 1], d[:, 0]), np.degrees(np.arccos(np.clip(d[:, 2], -1, 1)))


def _azimuth_elevation(d):
    """(azimuth, elevation) in degrees."""
    return np.degrees(np.arctan2(d[:, 1], d[:, 0])), np.degrees(np.arcsin(np.clip(d[:, 2], -1, 1)))


def _mark_alternatives(ax, d, alternatives) -> None:
    """The distinct alternatives as orange diamonds numbered by rank (2, 3, ...), in the
    coordinates of ``ax``'s panel (sphere, top view or azimuth / elevation plane)."""
    idx = np.asarray(list(alternatives), dtype=int)
    if idx.size == 0:
        return
    ranks = [str(r) for r in range(2, idx.size + 2)]
    if isinstance(ax, Axes3D):
        points = d[idx] * 1.04  # just outside the sphere, above the templates
        ax.scatter(*points.T, depthshade=False, **_ALT_STYLE)
        for rank, (x, y, z) in zip(ranks, points * 1.08, strict=True):
            ax.text(x, y, z, rank, fontsize=7, ha="center", va="center", zorder=7)
        return
    x, y = (_azimuth_polar if isinstance(ax, PolarAxes) else _azimuth_elevation)(d[idx])
    ax.scatter(x, y, **_ALT_STYLE)
    for rank, xi, yi in zip(ranks, x, y, strict=True):
        ax.annotate(rank, (xi, yi), xytext=(5, 4), textcoords="offset points", fontsize=7, zorder=7)


def _plot_top_view(ax, d, prob, pred_idx, gt_idx, ref_dir, cmap, min_size, max_size):
    sc = _scatter_2d(ax, _azimuth_polar, d, prob, pred_idx, gt_idx, ref_dir, cmap, min_size, max_size)
    polar_deg = _azimuth_polar(d)[1]
    r_max = 90.0 if polar_deg.max() <= 90.5 else 180.0
    ax.set_ylim(0, r_max + 4)
    ticks = np.arange(30, r_max + 1, 30)
    ax.set_yticks(ticks, [f"{90 - t:.0f}°" for t in ticks], fontsize=7, color="0.35")
    ax.set_rlabel_position(22.5)
    ax.tick_params(axis="x", labelsize=8)
    ax.grid(color="0.8", lw=0.6)
    return sc


def _plot_azimuth_elevation(ax, d, prob, pred_idx, gt_idx, ref_dir, cmap, min_size, max_size):
    sc = _scatter_2d(ax, _azimuth_elevation, d, prob, pred_idx, gt_idx, ref_dir, cmap, min_size, max_size)
    ax.set_xlim(-185, 185)
    ax.set_xticks(np.arange(-180, 181, 90))
    ax.set_xlabel("azimuth (deg)")
    ax.set_ylabel("elevation (deg)")
    ax.grid(color="0.9", lw=0.6)
    return sc


def plot_pose_distribution(
    target: Axes | Figure,
    directions,
    prob,
    predicted_idx: int,
    gt_idx: int | None = None,
    *,
    ref_direction=None,
    cmap: str = "viridis",
    colorbar: bool = True,
    title: str | None = None,
    elev: float = 25.0,
    azim: float = -60.0,
    min_size: float = 6.0,
    max_size: float = 90.0,
    alternatives=(),
):
    """Draw a pose distribution over template viewpoints.

    Args:
        target: an ``Axes3D`` (sphere), a polar ``Axes`` (top view), another ``Axes``
            (azimuth / elevation plane), or a ``Figure``, which receives a sphere and a top view
            side by side.
        directions: (N, 3) template camera directions (object frame, +z up), tensor or array.
        prob: (N,) probabilities of the templates.
        predicted_idx: index of the predicted template (red star).
        gt_idx: index of the ground-truth template (green ring), if known.
        ref_direction: (3,) direction of the reference camera (white triangle), if known.
        cmap, colorbar, title: colour map of the probabilities, whether to add a colour bar,
            axes title.
        elev, azim: 3D viewing angles in degrees.
        min_size, max_size: marker areas of the least and most likely template.
        alternatives: template indices of the distinct alternatives to the top-1, best first
            (``PoseResult.distinct_hypotheses[1:]``), numbered 2, 3, ...

    Returns:
        The axes drawn on (a tuple of two for a ``Figure``).
    """
    d = _numpy(directions)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    p = _numpy(prob)
    if d.shape != (p.shape[0], 3):
        raise ValueError(f"directions {d.shape} and prob {p.shape} do not match")
    ref = None if ref_direction is None else _numpy(ref_direction)
    pred = int(predicted_idx)
    gt = None if gt_idx is None else int(gt_idx)
    if isinstance(target, Figure):
        ax_sphere = target.add_subplot(1, 2, 1, projection="3d")
        ax_top = target.add_subplot(1, 2, 2, projection="polar")
        plot_pose_distribution(
            ax_sphere,
            d,
            p,
            pred,
            gt,
            ref_direction=ref,
            cmap=cmap,
            colorbar=False,
            title=title,
            elev=elev,
            azim=azim,
            min_size=min_size,
            max_size=max_size,
            alternatives=alternatives,
        )
        plot_pose_distribution(
            ax_top,
            d,
            p,
            pred,
            gt,
            ref_direction=ref,
            cmap=cmap,
            colorbar=colorbar,
            title="top view",
            min_size=min_size,
            max_size=max_size,
            alternatives=alternatives,
        )
        return ax_sphere, ax_top
    ax = target
    if isinstance(ax, Axes3D):
        sc = _plot_sphere(ax, d, p, pred, gt, ref, cmap, elev, azim, min_size, max_size)
    elif isinstance(ax, PolarAxes):
        sc = _plot_top_view(ax, d, p, pred, gt, ref, cmap, min_size, max_size)
    else:
        sc = _plot_azimuth_elevation(ax, d, p, pred, gt, ref, cmap, min_size, max_size)
    _mark_alternatives(ax, d, alternatives)
    if colorbar:
        cb = ax.figure.colorbar(sc, ax=ax, shrink=0.75, pad=0.1)
        cb.set_label("probability", fontsize=8)
        cb.ax.tick_params(labelsize=7)
    if title:
        ax.set_title(title, fontsize=10)
    return ax


def _image_array(image) -> np.ndarray:
    """(H, W, 3|4) or (H, W) array in [0, 1] from a tensor (C, H, W) / (H, W, C) or an array."""
    if isinstance(image, torch.Tensor):
        image = image.detach().cpu()
        if image.dim() == 3 and image.shape[0] in (1, 3, 4) and image.shape[-1] not in (3, 4):
            image = image.permute(1, 2, 0)
        image = image.float().numpy()
    a = np.asarray(image)
    if a.dtype == np.uint8:
        a = a.astype(np.float32) / 255.0
    if a.ndim == 3 and a.shape[-1] == 1:
        a = a[..., 0]
    return np.clip(a, 0.0, 1.0)


def _legend(fig: Figure, has_gt: bool, has_ref: bool, has_alternatives: bool = False) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="", marker="*", ms=13, mfc="red", mec="black", label="prediction")]
    if has_alternatives:
        handles.append(Line2D([], [], ls="", marker="D", ms=7, mfc="orange", mec="black",
                              label="distinct alternatives (2, 3, ...)"))
    if has_gt:
        handles.append(
            Line2D(
                [],
                [],
                ls="",
                marker="o",
                ms=12,
                mfc="none",
                mec="limegreen",
                mew=2.5,
                label="ground truth",
            )
        )
    if has_ref:
        handles.append(
            Line2D(
                [], [], ls="", marker="^", ms=9, mfc="white", mec="black", label="reference camera"
            )
        )
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False, fontsize=9)


def save_pose_figure(
    path: str | Path,
    ref_image,
    query_image,
    directions,
    prob,
    pred_idx: int,
    gt_idx: int | None = None,
    title: str | None = None,
    *,
    ref_direction=None,
    error_deg: float | None = None,
    dpi: int = 110,
    alternatives=(),
    confidence: float | None = None,
) -> Path:
    """Write a PNG: reference | query | distribution on the sphere | top view.

    Args:
        path: output file (parents are created).
        ref_image, query_image: (3, H, W) / (H, W, 3) / RGBA images in [0, 1] (tensor or array).
        directions, prob, pred_idx, gt_idx, ref_direction: as in :func:`plot_pose_distribution`.
        title: figure title.
        error_deg: geodesic error of the prediction, shown with the probabilities if given.
        alternatives: as in :func:`plot_pose_distribution`.
        confidence: ``PoseResult.confidence``, shown with the probabilities if given.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    p = _numpy(prob)
    fig = Figure(figsize=(15.5, 4.6))
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(1, 4, width_ratios=[1, 1, 1.45, 1.25], wspace=0.12)
    for i, (image, name) in enumerate([(ref_image, "reference"), (query_image, "query")]):
        ax = fig.add_subplot(grid[0, i])
        a = _image_array(image)
        ax.imshow(a, cmap="gray" if a.ndim == 2 else None, vmin=0, vmax=1)
        ax.set_title(name, fontsize=11)
        ax.set_xticks([])
        ax.set_yticks([])
    caption = f"p(top-1) = {p[int(pred_idx)]:.3f}, N = {p.shape[0]}"
    if gt_idx is not None:
        caption += f", p(gt) = {p[int(gt_idx)]:.3f}"
    if confidence is not None:
        caption += f"\nconfidence {confidence:.3g}"
    if error_deg is not None:
        caption += f"{', ' if confidence is not None else chr(10)}error {error_deg:.1f}°"
    ax_sphere = fig.add_subplot(grid[0, 2], projection="3d")
    plot_pose_distribution(
        ax_sphere,
        directions,
        p,
        pred_idx,
        gt_idx,
        ref_direction=ref_direction,
        colorbar=False,
        title=f"pose distribution\n{caption}",
        alternatives=alternatives,
    )
    ax_top = fig.add_subplot(grid[0, 3], projection="polar")
    plot_pose_distribution(
        ax_top,
        directions,
        p,
        pred_idx,
        gt_idx,
        ref_direction=ref_direction,
        title="top view (rings: elevation)",
        alternatives=alternatives,
    )
    _legend(fig, gt_idx is not None, ref_direction is not None, len(alternatives) > 0)
    if title:
        fig.suptitle(title, fontsize=12)
    fig.subplots_adjust(left=0.02, right=0.97, top=0.80 if title else 0.86, bottom=0.1)
    return atomic_savefig(fig, path, dpi=dpi)
