"""Figures: pose distributions on the viewpoint sphere."""

from nope_pl.viz.pose_plot import plot_pose_distribution, save_pose_figure

__all__ = ["plot_pose_distribution", "save_pose_figure"]
