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

import random
from typing import Any

import numpy as np
import torch
from lightning.fabric.plugins.io.torch_io import TorchCheckpointIO

from nope_pl.atomic import atomic_path

__all__ = [
    "RNG_KEY",
    "AtomicCheckpointIO",
    "ResumableRngState",
    "capture_rng_states",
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
