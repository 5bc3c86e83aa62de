"""Plots of the robustness sweeps: Acc30 vs occlusion ratio per model (the paper's Table 2),
and Acc30 per photo degradation."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from nope_pl.atomic import atomic_savefig

__all__ = ["plot_degradation_sweep", "plot_occlusion_sweep"]


def plot_occlusion_sweep(result, path: str | Path, paper: dict | None = None) -> Path:
    """Acc30 (left) and median error (right) vs occlusion ratio; the paper's curves dashed."""
    fig, (ax_acc, ax_med) = plt.subplots(1, 2, figsize=(10, 4))
    ratios_pct = [100 * r for r in result.ratios]
    for name, by_ratio in result.results.items():
        acc = [by_ratio[r].category_mean[1].acc_pct[30.0] for r in result.ratios]
        med = [by_ratio[r].category_mean[1].median_deg for r in result.ratios]
        ax_acc.plot(ratios_pct, acc, marker="o", label=name)
        ax_med.plot(ratios_pct, med, marker="o", label=name)
    if paper:
        for name, values in paper.items():
            if name != "ratios":
                ax_acc.plot([100 * r for r in paper["ratios"]], values, "--", alpha=0.6, label=name)
    ax_acc.set(xlabel="occluded share of the bbox (%)", ylabel="Acc30 (%)", ylim=(0, 100),
               title=f"top-1 Acc30, {result.split}")
    ax_med.set(xlabel="occluded share of the bbox (%)", ylabel="median error (deg)",
               title=f"top-1 median error, {result.split}")
    for ax in (ax_acc, ax_med):
        ax.grid(alpha=0.3)
    ax_acc.legend(fontsize=8)
    fig.tight_layout()
    path = atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
    return path


def plot_degradation_sweep(acc30: dict[str, dict[str, float]], path: str | Path) -> Path:
    """Horizontal bars: top-1 Acc30 per degradation (rows), one colour per model; the clean
    figure of each model as a dotted line, so a drop reads as the gap to it."""
    import numpy as np

    models = list(acc30)
    degradations = list(next(iter(acc30.values())))
    y = np.arange(len(degradations))
    height = 0.8 / max(1, len(models))
    fig, ax = plt.subplots(figsize=(7, 0.45 * len(degradations) + 1.2))
    for i, name in enumerate(models):
        values = [acc30[name][d] for d in degradations]
        bars = ax.barh(y + i * height, values, height, label=name)
        if "clean" in acc30[name]:
            ax.axvline(acc30[name]["clean"], color=bars.patches[0].get_facecolor(), ls=":", lw=1)
    ax.set_yticks(y + height * (len(models) - 1) / 2, degradations)
    ax.invert_yaxis()
    ax.set(xlabel="top-1 Acc30 (%)", xlim=(0, 100), title="degraded queries")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    path = atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
    return path
