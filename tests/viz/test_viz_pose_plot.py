"""The pose-distribution figure: every template a point on the sphere, prediction and ground
truth marked; ``save_pose_figure`` writes reference | query | sphere | top view as a PNG."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from matplotlib.figure import Figure
from matplotlib.image import imread
from matplotlib.projections.polar import PolarAxes
from mpl_toolkits.mplot3d import Axes3D

from nope_pl.geometry import viewpoint_directions
from nope_pl.viz import plot_pose_distribution, save_pose_figure

D = viewpoint_directions(1, "upper")  # 89 templates


def _two_mode_prob(gt: int) -> torch.Tensor:
    half_turn = D * torch.tensor([-1.0, -1.0, 1.0])
    score = torch.maximum(D @ D[gt], D @ half_turn[gt])
    return torch.softmax(score / 0.03, 0)


def _collection_at(ax, point) -> bool:
    """Whether some scatter collection of ``ax`` has exactly one point, at ``point``."""
    for c in ax.collections:
        offsets = np.asarray(c.get_offsets())
        if len(offsets) == 1 and np.allclose(offsets[0], point, atol=1e-6):
            return True
    return False


def test_save_pose_figure_writes_a_png(tmp_path):
    gt = 30
    prob = _two_mode_prob(gt)
    ref = torch.rand(3, 64, 64, generator=torch.Generator().manual_seed(0))  # (3, H, W) tensor
    query = (np.random.default_rng(0).random((64, 64, 4)) * 255).astype(np.uint8)  # RGBA uint8
    path = save_pose_figure(
        tmp_path / "sub" / "pose.png", ref, query, D, prob, int(prob.argmax()), gt,
        title="two modes", ref_direction=D[0], error_deg=3.0,
    )  # fmt: skip
    image = imread(path)
    assert image.ndim == 3 and image.shape[1] > 2 * image.shape[0]  # a wide strip of panels
    assert image[..., :3].std() > 0.05  # not blank


def test_save_pose_figure_without_ground_truth(tmp_path):
    prob = torch.softmax(D @ D[5] / 0.1, 0)
    gray = np.random.default_rng(1).random((32, 32))
    path = save_pose_figure(tmp_path / "pose.png", gray, gray, D, prob, 5)
    assert imread(path).shape[0] > 100


def test_figure_target_gets_sphere_and_top_view():
    fig = Figure()
    axes = plot_pose_distribution(fig, D, _two_mode_prob(30), 30, gt_idx=30)
    assert isinstance(axes[0], Axes3D) and isinstance(axes[1], PolarAxes)
    fig.canvas.draw()  # renders without error


def test_top_view_marks_prediction_at_its_azimuth_and_polar_angle():
    """Top view: angle = azimuth, radius = polar angle in degrees (0 = straight above)."""
    fig = Figure()
    ax = fig.add_subplot(projection="polar")
    pred, gt = 40, 12
    plot_pose_distribution(ax, D, _two_mode_prob(gt), pred, gt_idx=gt, colorbar=False)
    for idx in (pred, gt):
        x, y, z = D[idx].tolist()
        assert _collection_at(ax, (math.atan2(y, x), math.degrees(math.acos(z))))


def test_alternatives_are_numbered_diamonds_at_their_directions():
    """The distinct alternatives (pose.json "distinct" after the top-1): one orange diamond
    each at its template's direction, labelled 2, 3, ... in rank order."""
    fig = Figure()
    ax = fig.add_subplot(projection="polar")
    alternatives = [60, 3]
    plot_pose_distribution(ax, D, _two_mode_prob(12), 40, colorbar=False, alternatives=alternatives)
    diamonds = [c for c in ax.collections if len(c.get_offsets()) == 2]
    assert len(diamonds) == 1
    for idx, point in zip(alternatives, np.asarray(diamonds[0].get_offsets()), strict=True):
        x, y, z = D[idx].tolist()
        assert np.allclose(point, (math.atan2(y, x), math.degrees(math.acos(z))), atol=1e-6)
    assert [t.get_text() for t in ax.texts] == ["2", "3"]


def test_plain_axes_get_azimuth_elevation_plane():
    fig = Figure()
    ax = fig.add_subplot()
    plot_pose_distribution(ax, D.numpy(), _two_mode_prob(30).numpy(), 7)
    x, y, z = D[7].tolist()
    assert _collection_at(ax, (math.degrees(math.atan2(y, x)), math.degrees(math.asin(z))))
    assert ax.get_xlabel() == "azimuth (deg)"


def test_full_sphere_directions_and_shape_check():
    full = viewpoint_directions(0, "full")
    fig = Figure()
    ax = fig.add_subplot(projection="3d")
    plot_pose_distribution(ax, full, torch.full((42,), 1 / 42), 0)
    fig.canvas.draw()
    with pytest.raises(ValueError, match="do not match"):
        plot_pose_distribution(ax, full, torch.ones(5), 0)
