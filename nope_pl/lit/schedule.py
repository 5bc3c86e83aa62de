"""The learning-rate schedule of every trainable module: linear warm-up, then cosine decay.

One function, :func:`warmup_cosine_factor`, used by NOPE, PIZZA and the embedded autoencoder
through :func:`warmup_cosine_scheduler` (a ``LambdaLR`` stepped every optimiser step).
"""

from __future__ import annotations

import math

import torch

__all__ = ["total_training_steps", "warmup_cosine_factor", "warmup_cosine_scheduler"]


def warmup_cosine_factor(
    step: int,
    warmup_steps: int,
    total_steps: int | None,
    cosine: bool = True,
    min_ratio: float = 0.0,
    warmup_offset: int = 0,
) -> float:
    """Multiplier of the base learning rate at optimiser step ``step`` (0-based).

    Warm-up: ``(step + 1) / (warmup_steps + warmup_offset)`` for ``step < warmup_steps``
    (``warmup_offset=1`` starts the ramp at ``1 / (warmup_steps + 1)``, as the PIZZA baseline
    was trained). Then 1 (``cosine=False``, or no known ``total_steps``), or a cosine from 1 at
    the end of the warm-up to ``min_ratio`` at ``total_steps``.
    """
    if step < warmup_steps:
        return (step + 1) / (warmup_steps + warmup_offset)
    if not cosine or total_steps is None:
        return 1.0
    progress = min(1.0, (step - warmup_steps) / max(1, total_steps - warmup_steps))
    return min_ratio + (1.0 - min_ratio) * 0.5 * (1.0 + math.cos(math.pi * progress))


def warmup_cosine_scheduler(
    optimizer: torch.optim.Optimizer,
    warmup_steps: int,
    total_steps: int | None,
    cosine: bool = True,
    min_ratio: float = 0.0,
    warmup_offset: int = 0,
) -> dict:
    """Lightning's ``lr_scheduler`` entry (stepped per optimiser step) for the schedule above."""
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer,
        lambda step: warmup_cosine_factor(step, warmup_steps, total_steps, cosine, min_ratio,
                                          warmup_offset),
    )
    return {"scheduler": scheduler, "interval": "step", "frequency": 1}


def total_training_steps(module) -> int | None:
    """The run's optimiser steps as Lightning estimates them (None without a trainer/limit)."""
    if module._trainer is None:
        return None
    estimated = module.trainer.estimated_stepping_batches
    return int(estimated) if math.isfinite(estimated) else None
