"""Callbacks: every file the training / evaluation commands write is written here (atomically,
:mod:`nope_pl.atomic`)."""

from __future__ import annotations

from pathlib import Path

import lightning.pytorch as pl
import torch
from lightning.pytorch.callbacks import BasePredictionWriter

from nope_pl.atomic import atomic_path, atomic_write_json, atomic_write_text
from nope_pl.reporting import results_to_json, table1_rows, table_to_csv, table_to_markdown

__all__ = ["ResultsWriter", "ValidationSummary", "PredictionWriter", "run_dir"]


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
        for setting, by_split in results.items():
            header, rows = table1_rows(by_split, self.unseen_split)
            md_parts.append(f"## {type(pl_module).__name__} - setting: {setting}\n\n"
                            f"Acc in %, median in degrees.\n\n{table_to_markdown(header, rows)}\n")
            csv_parts.append("\n".join(f"{setting},{line}" if i else f"setting,{line}"
                                       for i, line in enumerate(table_to_csv(header, rows).strip().splitlines())))
        payload = {
            "model": type(pl_module).__name__,
            "checkpoint": trainer.ckpt_path,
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
