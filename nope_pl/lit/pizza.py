"""PIZZA baseline LightningModule: direct regression of ``R_query_ref`` with a geodesic loss.

Wiring only: evaluation (symmetry-aware errors, per-split metrics, ``test`` results) is
inherited from :class:`~nope_pl.lit.base.PoseModule`; the network is :class:`nope_pl.models.pizza.PizzaNet`, the loss
:func:`nope_pl.metrics.functional.geodesic_loss` (radians), the optimiser AdamW with a linear
warm-up and an optional cosine decay. Inputs are :class:`~nope_pl.data.batch.PairBatch` images,
so the DataModule must serve them (``serve_images: true``); appearance augmentation, when
wanted, is the DataModule's ``augment`` (applied after transfer to the device, training only).

PIZZA is a single-hypothesis regressor: :meth:`PizzaModule.predict_topk` repeats its one
prediction K times, so its top-3 / top-5 metrics equal its top-1. It needs no templates, so it
has one evaluation setting (the base's ``"default"``) and ignores the ``setting`` argument.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import torch

from nope_pl.data.batch import PairBatch
from nope_pl.lit.base import DEFAULT_MONITOR_SPLIT, PoseModule, PosePrediction
from nope_pl.lit.schedule import total_training_steps, warmup_cosine_scheduler
from nope_pl.metrics.functional import geodesic_error_deg, geodesic_loss
from nope_pl.models.pizza import PizzaNet, RotationHead

__all__ = ["PizzaModule"]

LrSchedule = Literal["constant", "cosine"]


class PizzaModule(PoseModule):
    """PIZZA: shared ResNet-18, concatenated features, MLP regressing ``R_query_ref``.

    Args:
        rotation_head: ``"axis_angle"`` (the paper's) or ``"6d"``, see :mod:`nope_pl.models.pizza`.
        hidden_dims: MLP hidden widths.
        dropout: dropout before each hidden layer of the MLP.
        backbone_weights_path: optional local torchvision ``resnet18`` state dict (ImageNet
            initialisation, see :mod:`nope_pl.models.resnet`); None trains from scratch.
        lr: AdamW base learning rate.
        weight_decay: AdamW weight decay.
        betas: AdamW betas.
        warmup_steps: optimiser steps of linear learning-rate warm-up.
        lr_schedule: ``"constant"`` after warm-up, or ``"cosine"`` decay to 0 at the end of
            training (``trainer.estimated_stepping_batches``).
        topk / thresholds_deg / monitor_split: evaluation, see
            :class:`~nope_pl.lit.base.PoseModule`.
    """

    def __init__(
        self,
        rotation_head: RotationHead = "axis_angle",
        hidden_dims: Sequence[int] = (512, 256),
        dropout: float = 0.0,
        backbone_weights_path: str | None = None,
        lr: float = 3e-4,
        weight_decay: float = 1e-4,
        betas: tuple[float, float] = (0.9, 0.999),
        warmup_steps: int = 100,
        lr_schedule: LrSchedule = "cosine",
        topk: tuple[int, ...] = (1, 3, 5),
        thresholds_deg: tuple[float, ...] = (15.0, 30.0),
        monitor_split: str = DEFAULT_MONITOR_SPLIT,
    ) -> None:
        super().__init__(topk=topk, thresholds_deg=thresholds_deg, monitor_split=monitor_split)
        if lr_schedule not in ("constant", "cosine"):
            raise ValueError(f"lr_schedule must be 'constant' or 'cosine', got {lr_schedule!r}")
        self.save_hyperparameters()
        self.net = PizzaNet(
            rotation_head=rotation_head,
            hidden_dims=tuple(hidden_dims),
            dropout=dropout,
            backbone_weights_path=backbone_weights_path,
        )

    @staticmethod
    def _images(batch: PairBatch) -> tuple[torch.Tensor, torch.Tensor]:
        if batch.ref_image is None or batch.query_image is None:
            raise ValueError(
                "PIZZA regresses from images but the batch has none: serve them from the "
                "DataModule (data.init_args.serve_images: true)"
            )
        return batch.ref_image, batch.query_image

    def forward(self, ref_image: torch.Tensor, query_image: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) x 2 -> (B, 3, 3) predicted ``R_query_ref``."""
        return self.net(ref_image, query_image)

    def predict_topk(self, batch: PairBatch, k: int, setting: str = "default") -> PosePrediction:
        """The single regressed rotation repeated ``k`` times (so top-k == top-1 for PIZZA).

        Returns:
            ``R_topk`` (B, K, 3, 3) candidate ``R_query_ref`` and ``scores`` (B, K), all zero
            (one hypothesis, no ranking).
        """
        R_pred = self(*self._images(batch))  # (B, 3, 3)
        R_topk = R_pred.unsqueeze(1).expand(-1, k, -1, -1)  # (B, K, 3, 3)
        return PosePrediction(R_topk=R_topk, scores=R_pred.new_zeros(R_pred.shape[0], k))

    def training_step(self, batch: PairBatch, batch_idx: int) -> torch.Tensor:
        R_pred = self(*self._images(batch))
        loss = geodesic_loss(R_pred, batch.R_query_ref)  # radians
        B = len(batch)
        self.log("train/loss", loss, prog_bar=True, batch_size=B)
        with torch.no_grad():  # symmetry-unaware, a training-progress signal only
            error_deg = geodesic_error_deg(R_pred, batch.R_query_ref)
        self.log("train/error_deg", error_deg.mean(), batch_size=B)
        self.log("train/acc30", (error_deg <= 30.0).float().mean() * 100.0, batch_size=B)
        return loss

    def configure_optimizers(self):
        hp = self.hparams
        # No weight decay on biases and BatchNorm parameters (the usual ResNet recipe).
        decay = [p for p in self.parameters() if p.requires_grad and p.dim() > 1]
        no_decay = [p for p in self.parameters() if p.requires_grad and p.dim() <= 1]
        optimizer = torch.optim.AdamW(
            [
                {"params": decay, "weight_decay": hp.weight_decay},
                {"params": no_decay, "weight_decay": 0.0},
            ],
            lr=hp.lr,
            betas=tuple(hp.betas),
        )
        schedule = warmup_cosine_scheduler(
            optimizer, hp.warmup_steps, total_training_steps(self),
            cosine=hp.lr_schedule == "cosine", warmup_offset=1,  # ramp from 1 / (warmup + 1)
        )
        return {"optimizer": optimizer, "lr_scheduler": schedule}
