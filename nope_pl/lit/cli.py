"""LightningCLI wiring for ``fit`` / ``validate`` / ``test`` / ``predict``.

Configs name the LightningModule and LightningDataModule by ``class_path`` (subclass mode), so
one CLI serves NOPE, the PIZZA baseline and the embedded-encoder training.

With ``--ckpt_path``, LightningCLI rebuilds the model from the checkpoint's hyperparameters,
which then override the config and the command line. That is right for the architecture, but
it would silently ignore ``test --ckpt_path X --model.init_args.test_template_level 3``. So
the options a module lists in ``EVALUATION_HPARAMS`` (template level, template settings,
chunk size, ...) come from the config and the command line, not from the checkpoint.
"""

from __future__ import annotations

import importlib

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

    def _parse_ckpt_path(self) -> None:
        subcommand = self.config.get("subcommand") if self.config else None
        model = self.config[subcommand].get("model") if subcommand else None
        keys = _evaluation_hparams(getattr(model, "class_path", None))
        init_args = getattr(model, "init_args", None)
        requested = {k: init_args[k] for k in keys if init_args is not None and k in init_args}
        super()._parse_ckpt_path()
        if not requested:
            return
        model = self.config[subcommand]["model"]
        saved = model.get("dict_kwargs")
        for key, value in requested.items():
            if saved is not None:
                saved.pop(key, None)  # the checkpoint's copy would override init_args
            if model.get("init_args") is not None:
                model["init_args"][key] = value


def _evaluation_hparams(class_path: str | None) -> tuple[str, ...]:
    if not class_path or "." not in class_path:
        return ()
    module_name, _, name = class_path.rpartition(".")
    try:
        cls = getattr(importlib.import_module(module_name), name)
    except (ImportError, AttributeError):
        return ()  # LightningCLI reports the bad class_path itself
    return tuple(getattr(cls, "EVALUATION_HPARAMS", ()))


def run_lightning_cli(argv: list[str]) -> int:
    NopeLightningCLI(args=argv)
    return 0
