"""Callbacks: every file the training / evaluation commands write is written here (atomically,
:mod:`nope_pl.atomic`)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import lightning.pytorch as pl
import torch
from lightning.pytorch.callbacks import BasePredictionWriter

from nope_pl.atomic import atomic_path, atomic_write_json, atomic_write_text
from nope_pl.progress import log_interval_s, progress_line
from nope_pl.reporting import results_to_json, table1_rows, table_to_csv, table_to_markdown

__all__ = ["LogProgress", "PredictionWriter", "ResultsWriter", "ValidationSummary", "run_dir"]


def run_dir(trainer: pl.Trainer) -> Path:
    """The run's directory (the first logger's version dir, else ``default_root_dir``)."""
    return Path(trainer.log_dir or trainer.default_root_dir)


class ResultsWriter(pl.Callback):
    """After ``test``: the paper's Table 1 per template setting as results.json/.csv/.md."""

    def __init__(self, unseen_split: str = "unseen") -> None:
        self.unseen_split = unseen_split

    def on_test_end(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        out = run_dir(trainer)  # every rank: trainer.log_dir is a collective under DDP
        results = getattr(pl_module, "test_results", None)
        if not results or not trainer.is_global_zero:
            return
        out.mkdir(parents=True, exist_ok=True)
        md_parts, csv_parts = [], []
        options = pl_module.evaluation_options() if hasattr(pl_module, "evaluation_options") else {}
        said = ", ".join(f"{name} {value}" for name, value in options.items())
        for setting, by_split in results.items():
            header, rows = table1_rows(by_split, self.unseen_split)
            md_parts.append(f"## {type(pl_module).__name__} - setting: {setting}\n\n"
                            f"Acc in %, median in degrees.{f' Evaluated with: {said}.' if said else ''}\n\n"
                            f"{table_to_markdown(header, rows)}\n")
            csv_parts.append("\n".join(f"{setting},{line}" if i else f"setting,{line}"
                                       for i, line in enumerate(table_to_csv(header, rows).strip().splitlines())))
        payload = {
            "model": type(pl_module).__name__,
            "checkpoint": trainer.ckpt_path,
            # the template bank's precision (``bank_dtype: auto`` resolved for the machine)
            **({"bank_dtype": pl_module.resolved_bank_dtype()}
               if hasattr(pl_module, "resolved_bank_dtype") else {}),
            **({"evaluation": options} if options else {}),  # how the figures were made
            "settings": {s: results_to_json(r) for s, r in results.items()},
        }
        atomic_write_json(out / "results.json", payload)
        atomic_write_text(out / "results.csv", "\n".join(csv_parts) + "\n")
        atomic_write_text(out / "results.md", "\n".join(md_parts))
        print("\n" + "\n".join(md_parts))
        print(f"results written to {out}/results.json, results.csv, results.md")


class ValidationSummary(pl.Callback):
    """At the end of ``fit``: the last validation table per category, and the best checkpoint."""

    def __init__(self, unseen_split: str = "unseen") -> None:
        self.unseen_split = unseen_split

    def on_fit_end(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        out = run_dir(trainer)  # every rank: trainer.log_dir is a collective under DDP
        results = getattr(pl_module, "last_val_results", None)
        if not results or not trainer.is_global_zero:
            return
        setting, by_split = next(iter(results.items()))
        header, rows = table1_rows(by_split, self.unseen_split)
        level = getattr(pl_module, "val_template_level", None)
        where = f"templates: {setting}, level {level}" if level is not None else f"setting: {setting}"
        text = (f"## last validation, step {trainer.global_step} ({type(pl_module).__name__}, {where})"
                f"\n\nAcc in %, median in degrees.\n\n{table_to_markdown(header, rows)}\n")
        ckpt = trainer.checkpoint_callback
        if ckpt is not None and ckpt.best_model_path:
            text += f"\nbest checkpoint: {ckpt.best_model_path} ({ckpt.monitor} = {float(ckpt.best_model_score):.2f})\n"
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "val_summary.md", text)
        print("\n" + text)


class PredictionWriter(BasePredictionWriter):
    """``predict``: one ``predictions_<split>.pt`` (tensors) and ``.csv`` (one row per pair)."""

    def __init__(self, output_dir: str | None = None) -> None:
        super().__init__(write_interval="epoch")
        self.output_dir = output_dir

    def write_on_epoch_end(self, trainer, pl_module, predictions, batch_indices) -> None:
        out = Path(self.output_dir) if self.output_dir else run_dir(trainer)
        out.mkdir(parents=True, exist_ok=True)
        per_loader = predictions if predictions and isinstance(predictions[0], list) else [predictions]
        rank = trainer.global_rank
        for records in per_loader:
            if not records:
                continue
            split = records[0]["split"]
            merged = {k: torch.cat([r[k] for r in records]) for k in records[0] if k != "split"}
            suffix = f"_rank{rank}" if trainer.world_size > 1 else ""
            with atomic_path(out / f"predictions_{split}{suffix}.pt") as tmp:
                torch.save(merged, tmp)
            lines = ["object_idx,ref_view,query_view,category_idx,top1_error_deg,top1_score,R_pred_row_major"]
            for i in range(len(merged["object_idx"])):
                R = " ".join(f"{v:.6f}" for v in merged["R_topk"][i, 0].flatten().tolist())
                lines.append(
                    f"{int(merged['object_idx'][i])},{int(merged['view_idx'][i, 0])},"
                    f"{int(merged['view_idx'][i, 1])},{int(merged['category_idx'][i])},"
                    f"{float(merged['error_deg'][i, 0]):.3f},{float(merged['scores'][i, 0]):.4f},{R}"
                )
            atomic_write_text(out / f"predictions_{split}{suffix}.csv", "\n".join(lines) + "\n")
            print(f"predictions for {split} written to {out}/predictions_{split}{suffix}.csv")


class LogProgress(pl.Callback):
    """Progress lines for logs: when stdout is not a terminal (a SLURM or ``nohup`` log), where
    the rich progress bar prints nothing, one line at most every ``interval_s`` seconds
    (default ``NOPE_PL_PROGRESS_S`` or 30) for training, validation and test::

        fit: 400/2400 step (17%), 4.3 step/s, 0:07:45 left, train/loss 0.2130

    On a terminal it stays silent and leaves the display to the progress bar.
    """

    def __init__(self, interval_s: float | None = None, force: bool = False) -> None:
        self.interval_s = interval_s
        self.force = force
        self._start = self._last = 0.0
        self._eval_start = self._eval_last = 0.0
        self._eval_done = 0

    @property
    def _active(self) -> bool:
        return self.force or not sys.stdout.isatty()

    def _interval(self) -> float:
        return log_interval_s() if self.interval_s is None else self.interval_s

    def on_train_start(self, trainer, pl_module) -> None:
        self._start = self._last = time.monotonic()
        self._first_step = self._step_at_last = trainer.global_step

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if not self._active or not trainer.is_global_zero:
            return
        now = time.monotonic()
        step, total = trainer.global_step, trainer.max_steps if trainer.max_steps > 0 else None
        if now - self._last < self._interval() and step != total and step != self._first_step + 1:
            return
        # the pace since the previous line, validation included (a paused job or a burst of
        # checkpointing shows, and passes, instead of dragging the average since the start)
        window = now - self._last
        rate = (step - self._step_at_last) / window if window > 0 else None
        self._last, self._step_at_last = now, step
        loss = trainer.callback_metrics.get("train/loss")
        extra = f"train/loss {float(loss):.4f}" if loss is not None else ""
        # the counts are this attempt's steps only (a resumed run starts past 0)
        line = progress_line("fit", step - self._first_step, None if total is None else total - self._first_step,
                             "step", now - self._start, extra, rate=rate)
        if self._first_step:
            line = line.replace("fit: ", f"fit (resumed at {self._first_step}, now {step}): ", 1)
        print(line, flush=True)

    def _eval_begin(self) -> None:
        self._eval_start = self._eval_last = time.monotonic()
        self._eval_done = 0

    def _eval_batch(self, trainer, stage: str) -> None:
        if not self._active or not trainer.is_global_zero:
            return
        self._eval_done += 1
        now = time.monotonic()
        loaders = trainer.num_val_batches if stage == "validate" else trainer.num_test_batches
        total = int(sum(loaders)) if loaders and all(n != float("inf") for n in loaders) else None
        if now - self._eval_last >= self._interval() or self._eval_done == total:
            self._eval_last = now
            print(progress_line(stage, self._eval_done, total, "batch", now - self._eval_start), flush=True)

    def on_validation_start(self, trainer, pl_module) -> None:
        self._eval_begin()

    def on_validation_batch_end(self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0) -> None:
        if not trainer.sanity_checking:
            self._eval_batch(trainer, "validate")

    def on_test_start(self, trainer, pl_module) -> None:
        self._eval_begin()

    def on_test_batch_end(self, trainer, pl_module, outputs, batch, batch_idx, dataloader_idx=0) -> None:
        self._eval_batch(trainer, "test")
