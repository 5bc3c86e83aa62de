"""Occlusion robustness sweep (the paper's Table 2).

Every model sees the SAME occluded queries: the occluder of a query image is drawn from a
generator seeded by ``(seed, object, query view)`` (:mod:`nope_pl.data.occlusion`), whatever
the model, batch or ratio order. References are never occluded. For NOPE the template banks
of a batch are predicted once and reused for every ratio.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch

from nope_pl.data.datamodule import PairDataModule
from nope_pl.data.occlusion import GaussianNoiseOcclusion
from nope_pl.lit.base import PoseModule
from nope_pl.metrics import PoseErrorResult
from nope_pl.sweeps.perturb import SweepProgress, evaluate_query_variants

__all__ = ["PAPER_TABLE2", "SweepResult", "run_occlusion_sweep"]

#: The paper's Table 2: Acc30 (%) on unseen ShapeNet categories per occlusion ratio.
PAPER_TABLE2 = {
    "ratios": (0.0, 0.05, 0.10, 0.15, 0.20, 0.25),
    "NOPE (paper)": (59.8, 54.3, 48.4, 45.1, 43.7, 40.5),
    "PIZZA (paper)": (48.9, 44.6, 33.3, 24.5, 18.2, 14.6),
}


@dataclass
class SweepResult:
    ratios: list[float]
    split: str
    results: dict[str, dict[float, PoseErrorResult]]  # model name -> ratio -> result

    def table(self) -> tuple[list[str], list[list]]:
        """Header and rows: one row per model and metric (mean over categories, top-1)."""
        header = ["model", "metric", *[f"{r:g}" for r in self.ratios]]
        rows = []
        for name, by_ratio in self.results.items():
            acc = [by_ratio[r].category_mean[1].acc_pct[30.0] for r in self.ratios]
            med = [by_ratio[r].category_mean[1].median_deg for r in self.ratios]
            rows += [[name, "acc30", *acc], [name, "median", *med]]
        return header, rows

    def to_json(self) -> dict:
        return {
            "split": self.split,
            "ratios": self.ratios,
            "models": {
                name: {
                    f"{r:g}": {
                        "acc30": res.category_mean[1].acc_pct[30.0],
                        "acc15": res.category_mean[1].acc_pct.get(15.0),
                        "median_deg": res.category_mean[1].median_deg,
                        "per_category_acc30": {
                            c: by_k[1].acc_pct[30.0] for c, by_k in res.per_category.items() if by_k[1].count
                        },
                    }
                    for r, res in by_ratio.items()
                }
                for name, by_ratio in self.results.items()
            },
        }


def evaluate_under_occlusion(
    model: PoseModule,
    datamodule: PairDataModule,
    split: str,
    ratios: list[float],
    seed: int = 0,
    device: str | torch.device = "cpu",
    progress: SweepProgress | None = None,
) -> dict[float, PoseErrorResult]:
    """Top-1 errors of ``model`` on ``split`` for every occlusion ratio (``progress``: resume
    an interrupted sweep, :class:`~nope_pl.sweeps.perturb.SweepProgress`)."""

    def occluded(ratio: float):
        occluder = GaussianNoiseOcclusion(ratio=ratio, seed=seed)

        def variant(batch, ids):
            image = occluder(batch.query_image, batch.query_mask, ids)
            return dataclasses.replace(batch, query_image=image, query_latent=None)

        return variant

    return evaluate_query_variants(model, datamodule, split, {r: occluded(r) for r in ratios},
                                   device, desc="occlusion sweep", progress=progress,
                                   settings={"seed": seed})


def run_occlusion_sweep(
    models: dict[str, PoseModule],
    datamodules: dict[str, PairDataModule],
    split: str,
    ratios: list[float],
    seed: int = 0,
    device: str | torch.device = "cpu",
    progress: SweepProgress | None = None,
) -> SweepResult:
    """Evaluate every model on the same occluded queries of ``split``."""
    results = {
        name: evaluate_under_occlusion(model, datamodules[name], split, ratios, seed, device, progress)
        for name, model in models.items()
    }
    return SweepResult(list(ratios), split, results)
