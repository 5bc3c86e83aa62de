"""Training the elevation head (:mod:`nope_pl.models.elevation`) on a pair dataset's latents.

Every training view (reference and query of each pair) is one example: its encoder latent and
the elevation of its camera, ``90 - polar angle``. The encoder is frozen and its latents come
from the DataModule's cache, so training takes minutes on a CPU. Validation reports the mean
absolute error and the share within 10 degrees per evaluation split. At the end of ``fit``
:class:`ExportElevationHead` writes ``<run dir>/elevation_head.{safetensors,json}``.

    python -m nope_pl fit --config configs/elevation/protocol.yaml
"""

from __future__ import annotations

import time
from pathlib import Path

import lightning.pytorch as pl
import torch

from nope_pl.data.batch import PairBatch
from nope_pl.geometry import camera_polar_deg
from nope_pl.lit.callbacks import run_dir
from nope_pl.lit.frozen import ReferencesFrozenEncoder
from nope_pl.lit.resume import ResumableRngState
from nope_pl.lit.schedule import total_training_steps, warmup_cosine_scheduler
from nope_pl.models.elevation import ElevationConfig, ElevationHead, save_head
from nope_pl.models.encoder import FrozenEncoder

__all__ = ["ElevationModule", "ExportElevationHead"]


def elevation_deg(R_cam_obj: torch.Tensor) -> torch.Tensor:
    """(B, 3, 3) object -> camera rotations -> (B,) camera elevation above the object's horizon."""
    return 90.0 - camera_polar_deg(R_cam_obj)


class ElevationModule(ReferencesFrozenEncoder, ResumableRngState, pl.LightningModule):
    """Frozen encoder + :class:`ElevationHead`, trained with soft-label cross-entropy.

    Args:
        head: architecture (:class:`~nope_pl.models.elevation.ElevationConfig`).
        encoder: as for :class:`~nope_pl.lit.nope.NopeModule` (``embedded`` by default).
        lr / weight_decay / warmup_steps: AdamW with warm-up and cosine decay.
    """

    def __init__(
        self,
        head: ElevationConfig | None = None,
        encoder: str = "embedded",
        encoder_subfolder: str | None = None,
        lr: float = 2e-3,
        weight_decay: float = 0.01,
        warmup_steps: int = 100,
    ) -> None:
        super().__init__()
        head = head if head is not None else ElevationConfig()
        if isinstance(head, dict):
            head = ElevationConfig(**head)
        from dataclasses import asdict

        self.save_hyperparameters({"head": asdict(head), "encoder": encoder,
                                   "encoder_subfolder": encoder_subfolder, "lr": lr,
                                   "weight_decay": weight_decay, "warmup_steps": warmup_steps})
        self.encoder = FrozenEncoder(encoder, subfolder=encoder_subfolder)
        self.head = ElevationHead(head)
        self._val_errors: dict[str, list[torch.Tensor]] = {}
        self.last_val_mae: dict[str, float] = {}

    def setup(self, stage: str) -> None:
        dm = self.trainer.datamodule if self._trainer is not None else None
        if dm is not None and hasattr(dm, "attach_latents"):
            self.encoder.to(self.trainer.strategy.root_device)
            dm.attach_latents(self.encoder, device=self.trainer.strategy.root_device)

    def _views(self, batch: PairBatch) -> tuple[torch.Tensor, torch.Tensor]:
        ref = batch.ref_latent if batch.ref_latent is not None else self.encoder.encode(batch.ref_image)
        query = (batch.query_latent if batch.query_latent is not None
                 else self.encoder.encode(batch.query_image))
        latents = torch.cat([ref, query])
        labels = torch.cat([elevation_deg(batch.R_ref), elevation_deg(batch.R_query)]).float()
        return latents, labels

    def training_step(self, batch: PairBatch, batch_idx: int) -> torch.Tensor:
        latents, labels = self._views(batch)
        loss = self.head.loss(latents, labels)
        self.log("train/loss", loss, prog_bar=True, batch_size=len(labels))
        return loss

    def validation_step(self, batch: PairBatch, batch_idx: int, dataloader_idx: int = 0) -> None:
        latents, labels = self._views(batch)
        # one view each (the mirror average, when the head is read with it, is measured by
        # scripts/elevation/category_cv.py: the cached latents have no flipped views)
        est = self.head.estimate_from_prob(self.head.probabilities(latents))
        split = self.trainer.datamodule.eval_splits[dataloader_idx]
        self._val_errors.setdefault(split, []).append((est.elevation_deg - labels).abs().cpu())

    def on_validation_epoch_end(self) -> None:
        for split, errors in self._val_errors.items():
            e = torch.cat(errors)
            self.last_val_mae[split] = float(e.mean())
            self.log(f"val/{split}/elevation_mae_deg", e.mean(), add_dataloader_idx=False)
            self.log(f"val/{split}/elevation_within10_pct", 100 * (e <= 10).float().mean(),
                     add_dataloader_idx=False)
        self._val_errors = {}

    def configure_optimizers(self):
        optimizer = torch.optim.AdamW(self.head.parameters(), lr=self.hparams.lr,
                                      weight_decay=self.hparams.weight_decay)
        schedule = warmup_cosine_scheduler(optimizer, self.hparams.warmup_steps,
                                           max(1, total_training_steps(self) or 1), min_ratio=0.05)
        return {"optimizer": optimizer, "lr_scheduler": schedule}


class ExportElevationHead(pl.Callback):
    """At the end of ``fit``: the head as ``<dirpath or run dir>/elevation_head.*`` (float16,
    with the encoder fingerprint, the training data and the last validation errors)."""

    def __init__(self, dirpath: str | None = None, name: str = "elevation_head") -> None:
        self.dirpath, self.name = dirpath, name
        self._start = time.time()

    def on_fit_start(self, trainer, pl_module) -> None:
        self._start = time.time()

    def on_fit_end(self, trainer, pl_module: ElevationModule) -> None:
        out = Path(self.dirpath) if self.dirpath else run_dir(trainer)
        if trainer.fast_dev_run or not trainer.is_global_zero:
            return
        dm = trainer.datamodule
        info = {
            "trained_on": {"root": str(getattr(dm, "root", "")),
                           "split": getattr(dm, "train_split", None),
                           "extra_train_roots": [str(r) for r in getattr(dm, "extra_train_roots", [])],
                           "hold_out_categories": list(getattr(dm, "hold_out_categories", []))},
            "global_step": trainer.global_step,
            "train_minutes": round((time.time() - self._start) / 60, 2),
            "val_elevation_mae_deg": {k: round(v, 2) for k, v in pl_module.last_val_mae.items()},
        }
        path = save_head(pl_module.head, out / self.name, pl_module.encoder.fingerprint, info)
        print(f"elevation head written to {path}")
