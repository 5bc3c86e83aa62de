"""What a resumed ``fit`` needs beyond Lightning's own state: RNG states, whole checkpoints.

Lightning restores the weights, optimizer, LR scheduler and loop counters from ``last.ckpt``;
the training order is restored by :class:`nope_pl.data.samplers.ResumableDataLoader`. What is
left is the RNG state (augmentation, dropout, the next epoch's shuffle seed): a module that
mixes in :class:`ResumableRngState` writes the torch / numpy / python generator states into
every checkpoint (plain tensors, ints and tuples only, so ``weights_only=True`` reads them) and
puts them back when training starts from that checkpoint, so a killed run that is resumed
trains on exactly the batches, augmentations and dropout masks it would have seen.

Under DDP the checkpoint holds rank 0's states and every rank restores them; seeded runs draw
the same streams on every rank, so nothing changes there.
"""

from __future__ import annotations

import math
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from lightning.fabric.plugins.io.torch_io import TorchCheckpointIO
from lightning.pytorch.callbacks import Callback

from nope_pl.atomic import atomic_path

__all__ = [
    "RNG_KEY",
    "AtomicCheckpointIO",
    "LOCK_NAME",
    "MetricsHistory",
    "ResumableRngState",
    "RunLock",
    "check_run_lock",
    "capture_rng_states",
    "read_metrics_history",
    "restore_rng_states",
]

#: checkpoint key of the generator states
RNG_KEY = "nope_pl_rng_states"


def capture_rng_states() -> dict[str, Any]:
    """The torch (CPU and CUDA), numpy and python generator states, as plain types."""
    kind, keys, pos, has_gauss, cached = np.random.get_state()
    state: dict[str, Any] = {
        "torch": torch.get_rng_state(),
        "numpy": {"kind": str(kind), "keys": torch.from_numpy(np.asarray(keys, dtype=np.int64)),
                  "pos": int(pos), "has_gauss": int(has_gauss), "cached_gaussian": float(cached)},
        "python": random.getstate(),
    }
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng_states(state: dict[str, Any]) -> None:
    """Put back what :func:`capture_rng_states` returned."""
    torch.set_rng_state(state["torch"])
    n = state["numpy"]
    np.random.set_state((n["kind"], n["keys"].numpy().astype(np.uint32), n["pos"], n["has_gauss"],
                         n["cached_gaussian"]))
    version, internal, gauss = state["python"]
    random.setstate((version, tuple(internal), gauss))
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


class ResumableRngState:
    """LightningModule mixin: RNG states saved with every checkpoint, restored on resume."""

    _pending_rng_states: dict[str, Any] | None = None

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        super().on_save_checkpoint(checkpoint)
        checkpoint[RNG_KEY] = capture_rng_states()

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        super().on_load_checkpoint(checkpoint)
        self._pending_rng_states = checkpoint.get(RNG_KEY)

    def on_train_start(self) -> None:
        super().on_train_start()
        # after the restore and the sanity check, before the first training batch is drawn
        if self._pending_rng_states is not None:
            restore_rng_states(self._pending_rng_states)
            self._pending_rng_states = None


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning checkpoint writer that never leaves a truncated ``.ckpt``.

    Lightning's own writer streams into the target file, so a job killed while it saves
    ``last.ckpt`` would leave a file that cannot resume. This one writes a temporary sibling
    and renames it into place. The CLI installs it by default.
    """

    def save_checkpoint(self, checkpoint: dict[str, Any], path, storage_options=None) -> None:
        if storage_options is not None:
            raise TypeError("AtomicCheckpointIO takes no storage_options")
        with atomic_path(path) as tmp:
            super().save_checkpoint(checkpoint, tmp)


# --------------------------------------------------------------------------- run lock
#: file in a run's version folder while a ``fit`` trains into it
LOCK_NAME = "fit.lock"


def _process_alive(pid: int) -> bool:
    """True when ``pid`` runs on this host and is a Python process (a recycled PID is not)."""
    import os

    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    cmdline = Path(f"/proc/{pid}/cmdline")
    if cmdline.exists():
        try:
            return b"python" in cmdline.read_bytes() or b"nope_pl" in cmdline.read_bytes()
        except OSError:
            return True
    return True


def check_run_lock(version_dir: str | Path, option: str = "--ckpt_path last") -> None:
    """Refuse to train into ``version_dir`` while another live ``fit`` on this host holds it.

    A second ``fit --ckpt_path last`` on a running run would resume the same version, reset its
    ``metrics.csv`` and race the first process for ``last.ckpt``. A lock left by a killed or
    pre-empted job (its process gone) is stale and ignored; one from another host cannot be
    checked from here and is reported, then taken over (a re-queued SLURM job starts on another
    node after the first one ended).
    """
    import json
    import socket
    import warnings

    from nope_pl.errors import CheckpointError, NopeWarning

    lock = Path(version_dir) / LOCK_NAME
    if not lock.is_file():
        return
    try:
        held = json.loads(lock.read_text())
        host, pid = str(held["host"]), int(held["pid"])
    except (OSError, ValueError, KeyError, TypeError):
        return  # unreadable: a torn write of a killed job, nothing to protect
    if host != socket.gethostname():
        warnings.warn(f"{lock}: held by pid {pid} on {host} (started {held.get('started')}); "
                      "it cannot be checked from this host, taking the run over", NopeWarning,
                      stacklevel=2)
        return
    if _process_alive(pid):
        raise CheckpointError(
            f"{option}: {version_dir} is being trained by process {pid} on this host (started "
            f"{held.get('started')}, {lock}); stop that process first, or train into another run "
            "(--trainer.default_root_dir, or without --ckpt_path)"
        )


class RunLock(Callback):
    """Holds ``<version dir>/fit.lock`` (host, pid, start time) while ``fit`` trains, on the
    global-zero rank; removed at the end. See :func:`check_run_lock`."""

    def __init__(self) -> None:
        self._lock: Path | None = None

    def setup(self, trainer, pl_module, stage: str) -> None:
        if stage != "fit":
            return
        log_dir = trainer.log_dir  # a collective under DDP (a broadcast): every rank asks
        if not trainer.is_global_zero or log_dir is None:
            return
        import datetime
        import json
        import os
        import socket

        from nope_pl.atomic import atomic_write_text

        version_dir = Path(log_dir)
        check_run_lock(version_dir)
        version_dir.mkdir(parents=True, exist_ok=True)
        self._lock = version_dir / LOCK_NAME
        atomic_write_text(self._lock, json.dumps({
            "host": socket.gethostname(), "pid": os.getpid(),
            "started": datetime.datetime.now().isoformat(timespec="seconds"),
        }))

    def teardown(self, trainer, pl_module, stage: str) -> None:
        if self._lock is not None:
            self._lock.unlink(missing_ok=True)
            self._lock = None


def read_metrics_history(version_dir: str | Path, before_step: float = math.inf) -> list[dict[str, float]]:
    """The rows of ``<version_dir>/metrics.csv`` logged before ``before_step`` (the step of the
    checkpoint a run resumes from; later rows are logged again by the resumed run; every row by
    default), as ``{key: value}`` dicts without the empty cells; [] without a file."""
    import csv

    path = Path(version_dir) / "metrics.csv"
    if not path.is_file():
        return []
    rows = []
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            values = {k: float(v) for k, v in row.items() if k and v not in (None, "")}
            if "step" in values and values["step"] < before_step:
                values["step"] = int(values["step"])
                if "epoch" in values:
                    values["epoch"] = int(values["epoch"])
                rows.append(values)
    return rows


class MetricsHistory(Callback):
    """Keeps a resumed run's earlier ``metrics.csv`` rows.

    Lightning's ``CSVLogger`` deletes the ``metrics.csv`` of a version folder it logs into again,
    so every ``fit --ckpt_path last`` used to start the file afresh and the validation curve of
    the steps before the resume was lost. The rows read before the logger starts
    (:func:`read_metrics_history`) are handed to the CSV logger of that folder when ``fit``
    starts, so the file it writes holds the whole run.
    """

    def __init__(self, version_dir: str | Path, rows: list[dict[str, float]]) -> None:
        self.version_dir = Path(version_dir).resolve()
        self.rows = rows

    def setup(self, trainer, pl_module, stage: str) -> None:
        if stage != "fit" or not self.rows or not trainer.is_global_zero:
            return
        from lightning.pytorch.loggers import CSVLogger

        for logger in trainer.loggers:
            if isinstance(logger, CSVLogger) and Path(logger.log_dir).resolve() == self.version_dir:
                logger.experiment.metrics[:0] = self.rows  # the writer deleted the old file here
                logger.save()
                self.rows = []
                return
