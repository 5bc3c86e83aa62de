"""Shared evaluation wiring for every pose model (NOPE, PIZZA, the priors): top-k predictions to metrics.

A subclass implements :meth:`PoseModule.predict_topk`; this base turns predictions
into symmetry-aware errors and per-split :class:`~nope_pl.metrics.PoseErrorMetric` states for
validation and test, and into per-pair records for ``predict``. File output (results tables,
prediction files) lives in :mod:`nope_pl.lit.callbacks`, not here.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass

import lightning.pytorch as pl
import torch
from torch import nn

from nope_pl.data.batch import PairBatch
from nope_pl.inference.checkpoint import CLASS_KEY
from nope_pl.lit.resume import ResumableRngState
from nope_pl.metrics import PoseErrorMetric, PoseErrorResult, pose_error_deg

__all__ = ["PosePrediction", "PoseModule"]



@dataclass
class PosePrediction:
    """Ranked candidate relative rotations for a batch of pairs."""

    R_topk: torch.Tensor  # (B, K, 3, 3) candidate R_query_ref, best first
    scores: torch.Tensor  # (B, K) higher is better (log-probability for NOPE)
    extras: dict[str, torch.Tensor] | None = None  # e.g. entropy (B,), num_modes (B,)


#: the split whose top-1 Acc30 is ``val/acc30``, the checkpoint monitor: the novel instances
#: (new objects of the training categories), a development split. Never the unseen categories:
#: they are test data, and a checkpoint chosen on them reports a figure the choice has raised.
DEFAULT_MONITOR_SPLIT = "novel_instances"


class PoseModule(ResumableRngState, pl.LightningModule):
    """Base LightningModule: evaluation on the DataModule's ``eval_splits``.

    Args:
        topk: the k of the top-k metrics (the paper reports 1, 3, 5).
        thresholds_deg: accuracy thresholds in degrees.
        monitor_split: split whose top-1 Acc30 is logged as ``val/acc30`` (checkpoint monitor;
            :data:`DEFAULT_MONITOR_SPLIT`, or ``held_out`` in a category cross-validation).
    """

    def __init__(
        self,
        topk: tuple[int, ...] = (1, 3, 5),
        thresholds_deg: tuple[float, ...] = (15.0, 30.0),
        monitor_split: str = DEFAULT_MONITOR_SPLIT,
    ) -> None:
        super().__init__()
        self.topk = tuple(topk)
        self.thresholds_deg = tuple(thresholds_deg)
        self.monitor_split = monitor_split
        self.eval_metrics = nn.ModuleDict()  # "<stage>:<setting>:<split>" -> PoseErrorMetric
        self.test_results: dict[str, dict[str, PoseErrorResult]] = {}  # setting -> split -> res
        self.last_val_results: dict[str, dict[str, PoseErrorResult]] = {}
        self._eval_splits: list[str] = []
        self._category_lookups: dict[str, torch.Tensor] = {}  # split -> (C,) metric position

    # ------------------------------------------------------------------ to implement
    @abstractmethod
    def predict_topk(self, batch: PairBatch, k: int, setting: str) -> PosePrediction:
        """Ranked candidates of ``R_query_ref`` for every pair of the batch."""

    def eval_settings(self, stage: str) -> list[str]:
        """Named evaluation settings (e.g. template sets); one metric set each."""
        return ["default"]

    # ------------------------------------------------------------------ wiring
    def on_save_checkpoint(self, checkpoint: dict) -> None:
        super().on_save_checkpoint(checkpoint)  # + RNG states (nope_pl.lit.resume)
        checkpoint[CLASS_KEY] = f"{type(self).__module__}:{type(self).__qualname__}"

    def setup(self, stage: str) -> None:
        dm = self.trainer.datamodule if self._trainer is not None else None
        if dm is None or not hasattr(dm, "eval_splits"):
            return
        self._eval_splits = list(dm.eval_splits)
        if stage == "fit" and self.monitor_split not in self._eval_splits:
            raise ValueError(
                f"model.init_args.monitor_split {self.monitor_split!r} is not an evaluation split of the "
                f"data (data.init_args.eval_splits: {self._eval_splits}): val/acc30, the checkpoint "
                "monitor, would never be logged"
            )
        # batches carry the datamodule's category index; each split's metric counts its own
        self._category_lookups = {split: dm.category_lookup(split) for split in self._eval_splits}
        for stage_name in ("val", "test"):
            for setting in self.eval_settings(stage_name):
                for split in self._eval_splits:
                    key = f"{stage_name}:{setting}:{split}"
                    if key not in self.eval_metrics:
                        self.eval_metrics[key] = PoseErrorMetric(
                            dm.split_categories(split), self.topk, self.thresholds_deg
                        )

    def _split_name(self, dataloader_idx: int) -> str:
        return self._eval_splits[dataloader_idx] if self._eval_splits else str(dataloader_idx)

    def _local_category_idx(self, split: str, category_idx: torch.Tensor) -> torch.Tensor:
        lookup = self._category_lookups.get(split)
        if lookup is None:
            raise RuntimeError(f"no category map for evaluation split {split!r}: evaluate through a "
                               "PairDataModule (trainer.validate/test(model, datamodule=...))")
        if lookup.device != category_idx.device:
            lookup = self._category_lookups[split] = lookup.to(category_idx.device)
        return lookup[category_idx]

    def errors_deg(self, batch: PairBatch, prediction: PosePrediction) -> torch.Tensor:
        """(B, K) symmetry-aware geodesic errors of the ranked candidates, degrees."""
        return pose_error_deg(
            prediction.R_topk,
            batch.R_query_ref,
            batch.R_ref,
            batch.symmetry_kind,
            batch.symmetry_axis,
            batch.symmetry_order,
        )

    def _eval_step(self, stage: str, batch: PairBatch, dataloader_idx: int) -> None:
        split = self._split_name(dataloader_idx)
        for setting in self.eval_settings(stage):
            prediction = self.predict_topk(batch, max(self.topk), setting)
            errors = self.errors_deg(batch, prediction)
            metric = self.eval_metrics[f"{stage}:{setting}:{split}"]
            metric.update(errors, self._local_category_idx(split, batch.category_idx))

    def validation_step(self, batch: PairBatch, batch_idx: int, dataloader_idx: int = 0) -> None:
        self._eval_step("val", batch, dataloader_idx)

    def test_step(self, batch: PairBatch, batch_idx: int, dataloader_idx: int = 0) -> None:
        self._eval_step("test", batch, dataloader_idx)

    def _compute_stage(self, stage: str) -> dict[str, dict[str, PoseErrorResult]]:
        results: dict[str, dict[str, PoseErrorResult]] = {}
        for key, metric in self.eval_metrics.items():
            stage_name, setting, split = key.split(":")
            if stage_name != stage or not metric.update_called:
                continue
            results.setdefault(setting, {})[split] = metric.compute()
            metric.reset()
        return results

    def _log_results(self, stage: str, results: dict[str, dict[str, PoseErrorResult]]) -> None:
        settings = self.eval_settings(stage)
        for setting, by_split in results.items():
            prefix = stage if setting == settings[0] else f"{stage}_{setting}"
            for split, result in by_split.items():
                flat = result.to_flat_dict(prefix=f"{prefix}/{split}/")
                # the full tables go to the results files; the logger gets the category means
                # (and top-1 only on test, whose logged metrics Lightning prints in full)
                keep = {
                    k: v for k, v in flat.items()
                    if "/mean/" in k and (stage == "val" or "/top1/" in k)
                }
                self.log_dict(keep, sync_dist=False, add_dataloader_idx=False)
        main = results.get(settings[0], {}).get(self.monitor_split)
        if main is not None:
            self.log(f"{stage}/acc30", main.category_mean[1].acc_pct[30.0], prog_bar=True,
                     add_dataloader_idx=False)
            self.log(f"{stage}/median", main.category_mean[1].median_deg, prog_bar=True,
                     add_dataloader_idx=False)

    def on_validation_epoch_end(self) -> None:
        results = self._compute_stage("val")
        if results and not self.trainer.sanity_checking:
            self.last_val_results = results
        self._log_results("val", results)

    def on_test_epoch_end(self) -> None:
        self.test_results = self._compute_stage("test")
        self._log_results("test", self.test_results)

    def predict_step(self, batch: PairBatch, batch_idx: int, dataloader_idx: int = 0) -> dict:
        """Per-pair records (moved to CPU) for :class:`nope_pl.lit.callbacks.PredictionWriter`."""
        setting = self.eval_settings("test")[0]
        prediction = self.predict_topk(batch, max(self.topk), setting)
        errors = self.errors_deg(batch, prediction)
        record = {
            "split": self._split_name(dataloader_idx),
            "object_idx": batch.object_idx,
            "view_idx": batch.view_idx,
            "category_idx": batch.category_idx,
            "R_query_ref_gt": batch.R_query_ref,
            "R_topk": prediction.R_topk,
            "scores": prediction.scores,
            "error_deg": errors,
        }
        for name, value in (prediction.extras or {}).items():
            record[name] = value
        return {k: (v.detach().cpu() if isinstance(v, torch.Tensor) else v) for k, v in record.items()}
