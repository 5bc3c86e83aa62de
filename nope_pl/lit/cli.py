"""LightningCLI wiring for ``fit`` / ``validate`` / ``test`` / ``predict``.

Configs name the LightningModule and LightningDataModule by ``class_path`` (subclass mode), so
one CLI serves NOPE, the PIZZA baseline and the embedded-encoder training.
"""

from __future__ import annotations

from lightning.pytorch.cli import LightningCLI

__all__ = ["NopeLightningCLI", "run_lightning_cli"]


class NopeLightningCLI(LightningCLI):
    """LightningCLI with the project's defaults (seeded, subclass mode, config saved per run)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("subclass_mode_model", True)
        kwargs.setdefault("subclass_mode_data", True)
        kwargs.setdefault("seed_everything_default", 0)
        kwargs.setdefault("save_config_kwargs", {"overwrite": True})
        kwargs.setdefault("auto_configure_optimizers", False)
        super().__init__(*args, **kwargs)


def run_lightning_cli(argv: list[str]) -> int:
    NopeLightningCLI(args=argv)
    return 0
