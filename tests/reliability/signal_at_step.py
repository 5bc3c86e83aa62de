"""A callback that plays SLURM's pre-emption on a real multi-process fit (requeue tests).

At training step ``step`` every rank sends itself SIGUSR1, the signal SLURM sends to all tasks
90 s before the time limit (``#SBATCH --signal=SIGUSR1@90``). Lightning's handler then saves
the pre-emption checkpoint (all ranks together) and rank 0 calls ``scontrol requeue``. SLURM
then ends the job: here each rank SIGKILLs itself. The signal is raised at the same point of
the step on every rank, so the handler's collective checkpoint save cannot interleave with a
gradient all-reduce (a real SLURM signal arrives at arbitrary points; Lightning accepts that).
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import lightning.pytorch as pl


class SignalAtStep(pl.Callback):
    def __init__(self, step: int, marker: str) -> None:
        self.step, self.marker = step, Path(marker)

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        mine = self.marker.with_name(f"{self.marker.name}.rank{trainer.global_rank}")
        if trainer.global_step == self.step and not mine.exists():
            mine.touch()
            os.kill(os.getpid(), signal.SIGUSR1)  # Lightning's handler runs before the next line
            os.kill(os.getpid(), signal.SIGKILL)  # the job ends, as SLURM's requeue ends it
