"""A callback that SIGKILLs its own ``fit`` process once, at a given step (resume tests)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import lightning.pytorch as pl


class KillAtStep(pl.Callback):
    """Kill the process with SIGKILL (no cleanup, no checkpoint) after training step ``step``;
    ``marker`` records that it happened, so the re-run of the same command goes on."""

    def __init__(self, step: int, marker: str) -> None:
        self.step, self.marker = step, Path(marker)

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if trainer.global_step == self.step and not self.marker.exists():
            self.marker.touch()
            os.kill(os.getpid(), signal.SIGKILL)
