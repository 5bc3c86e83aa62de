"""Checkpoints that reference the frozen encoder instead of embedding its weights.

The encoder never trains, so storing it in every checkpoint only costs space (the SD VAE:
~335 MB per file). A module that mixes in :class:`ReferencesFrozenEncoder` drops the
``encoder.*`` weights when a checkpoint is written and records the encoder's source and
weight fingerprint instead. When a checkpoint is read, the module's own encoder (built from
the stored or overriding ``encoder`` argument) must have that fingerprint: a different
encoder would make every latent wrong, so it is refused with one line naming both. Its
weights then stand in for the missing ones. Checkpoints written before this (with the encoder
inside) still load unchanged.
"""

from __future__ import annotations

from typing import Any

from nope_pl.errors import CheckpointError

__all__ = ["ENCODER_KEY", "ReferencesFrozenEncoder"]

#: checkpoint key of the encoder reference: {"source": ..., "fingerprint": ...}
ENCODER_KEY = "nope_pl_encoder"
_PREFIX = "encoder."


class ReferencesFrozenEncoder:
    """LightningModule mixin for modules with a frozen ``self.encoder`` (a FrozenEncoder)."""

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        super().on_save_checkpoint(checkpoint)
        state = checkpoint.get("state_dict", {})
        for key in [k for k in state if k.startswith(_PREFIX)]:
            del state[key]
        checkpoint[ENCODER_KEY] = {"source": str(getattr(self.encoder, "pretrained", "")),
                                   "fingerprint": self.encoder.fingerprint}

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        super().on_load_checkpoint(checkpoint)
        fill_encoder_weights(self, checkpoint)


def fill_encoder_weights(module, checkpoint: dict[str, Any]) -> None:
    """Check the referenced encoder and put the module's encoder weights into the state dict."""
    ref = checkpoint.get(ENCODER_KEY)
    state = checkpoint.get("state_dict")
    if ref is None or state is None or any(k.startswith(_PREFIX) for k in state):
        return  # an older checkpoint with the encoder inside, or nothing to fill
    have = module.encoder.fingerprint
    if ref.get("fingerprint") != have:
        raise CheckpointError(
            f"checkpoint: trained with encoder {ref.get('source')!r} (fingerprint "
            f"{ref.get('fingerprint')}), but the encoder given now ({module.encoder.pretrained!r}) "
            f"has fingerprint {have}; point the encoder option (--encoder, "
            "model.init_args.encoder) at the one it was trained with"
        )
    for key, value in module.encoder.state_dict().items():
        state[_PREFIX + key] = value
