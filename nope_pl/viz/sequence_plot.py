"""The estimated rotation over a sequence of queries (a folder of images or a video)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from nope_pl.atomic import atomic_savefig  # noqa: E402

__all__ = ["plot_rotation_over_time"]


def plot_rotation_over_time(records: list[dict], path: str | Path) -> Path:
    """Top: rotation angle of ``R_query_ref`` (away from the reference view) per frame, ambiguous
    frames marked. Bottom: the top-1 template probability. x: time when known, else frame."""
    use_time = all(r.get("time_s") is not None for r in records) and records
    x = [r["time_s"] if use_time else r["frame"] for r in records]
    fig, (ax_angle, ax_score) = plt.subplots(2, 1, figsize=(9, 5), sharex=True,
                                             gridspec_kw={"height_ratios": [2, 1]})
    ax_angle.plot(x, [r["angle_deg"] for r in records], marker=".", lw=1, label="top-1")
    amb = [(xi, r["angle_deg"]) for xi, r in zip(x, records, strict=True) if r["is_ambiguous"]]
    if amb:
        ax_angle.scatter(*zip(*amb, strict=True), marker="o", facecolors="none", edgecolors="red",
                         s=60, label="ambiguous (several modes)")
    ax_angle.set(ylabel="rotation from the reference (deg)", ylim=(0, 180))
    ax_angle.legend(fontsize=8, loc="upper right")
    ax_score.plot(x, [r["score"] for r in records], color="tab:green", lw=1)
    ax_score.set(xlabel="time (s)" if use_time else "frame", ylabel="top-1 probability")
    for ax in (ax_angle, ax_score):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
    return path
