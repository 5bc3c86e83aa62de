"""Reading a checkpoint: once, and without running any code stored in it.

A ``.ckpt`` file is a pickle, and a pickle can call any function while it is read. Checkpoints
are exchanged between researchers, so every checkpoint in this project is read here with
``torch.load(weights_only=True)``: tensors, numbers, strings, lists and dicts only. The
project's modules store only such plain types (their hyperparameters are plain dicts, their
class is a ``"module:Qualname"`` string), so nothing is lost. A file that needs more is refused
with a one-line :class:`~nope_pl.errors.CheckpointError`.

This module is the one home of "what is in a checkpoint": the class path, the module's and the
DataModule's hyperparameters, the weights. :func:`read_checkpoint` reads the file once;
:meth:`Checkpoint.build` makes the LightningModule from what was read, without a second read.
"""

from __future__ import annotations

import importlib
import inspect
import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from nope_pl.errors import CheckpointError

__all__ = [
    "CLASS_KEY",
    "Checkpoint",
    "eval_datamodule_for_checkpoint",
    "load_pose_module",
    "read_checkpoint",
]

#: checkpoint key naming the LightningModule class (``"module:Qualname"``), written by
#: :meth:`nope_pl.lit.base.PoseModule.on_save_checkpoint`
CLASS_KEY = "nope_pl_class"

#: modules whose classes a checkpoint may name; a class path elsewhere is refused, so a file
#: cannot make :meth:`Checkpoint.build` import an arbitrary module
_ALLOWED_PACKAGE = "nope_pl."

#: stored hyperparameters :meth:`Checkpoint.build` leaves at the class's defaults (unless
#: overridden): ``init_weights`` is where training started (the weights are here), ``two_way``
#: and ``mirror_pair`` how ``test`` ranks, not properties of the weights (checkpoints before
#: 2026-12-20 store the then default two_way 0, not a choice; the CLI's ``test --ckpt_path``
#: ignores them as well)
NOT_READ_BACK = ("init_weights", "two_way", "mirror_pair")


@dataclass(frozen=True)
class Checkpoint:
    """What one checkpoint file holds, read once with ``weights_only=True``."""

    path: Path
    class_path: str | None  # "module:Qualname" of the LightningModule, None if not ours
    hyper_parameters: dict[str, Any]
    datamodule_hyper_parameters: dict[str, Any]
    state_dict: dict[str, torch.Tensor]
    global_step: int | None = None
    extra: dict[str, Any] = field(default_factory=dict, repr=False)  # the rest of the file

    @property
    def image_size(self) -> int | None:
        """Training image size recorded by ``PairDataModule`` (None if absent)."""
        size = self.datamodule_hyper_parameters.get("image_size")
        return None if size is None else int(size)

    @property
    def data_root(self) -> str | None:
        """Dataset root recorded by ``PairDataModule`` (None if absent)."""
        root = self.datamodule_hyper_parameters.get("root")
        return None if root is None else str(root)

    def module_class(self, expected: type | None = None) -> type:
        """The LightningModule class the checkpoint names (a subclass of ``expected``)."""
        if self.class_path is None:
            raise CheckpointError(
                f"checkpoint {self.path}: not written by a nope_pl model (no {CLASS_KEY!r} entry)"
            )
        module_name, _, qualname = self.class_path.partition(":")
        if not module_name.startswith(_ALLOWED_PACKAGE) or not qualname:
            raise CheckpointError(
                f"checkpoint {self.path}: names class {self.class_path!r}, which is not a nope_pl model"
            )
        try:
            cls = importlib.import_module(module_name)
            for part in qualname.split("."):
                cls = getattr(cls, part)
        except (ImportError, AttributeError) as e:
            raise CheckpointError(
                f"checkpoint {self.path}: model class {self.class_path!r} not found in this version "
                f"of nope_pl ({e})"
            ) from e
        if not isinstance(cls, type) or (expected is not None and not issubclass(cls, expected)):
            want = expected.__name__ if expected is not None else "a LightningModule"
            raise CheckpointError(
                f"checkpoint {self.path}: holds a {self.class_path.rpartition(':')[2]}, not {want}"
            )
        return cls

    def build(self, expected: type | None = None, **overrides: Any):
        """The LightningModule with the checkpoint's hyperparameters and weights, in eval mode.

        Args:
            expected: the base class the model must derive from (e.g. ``NopeModule``).
            overrides: constructor arguments that replace the stored ones (e.g. ``encoder``).
        """
        cls = self.module_class(expected)
        accepted = set(inspect.signature(cls.__init__).parameters) - {"self"}
        kwargs = {k: v for k, v in self.hyper_parameters.items() if k in accepted}
        for name in NOT_READ_BACK:
            kwargs.pop(name, None)
        kwargs.update(overrides)
        try:
            model = cls(**kwargs)
        except (TypeError, ValueError) as e:
            raise CheckpointError(
                f"checkpoint {self.path}: its hyperparameters do not build a {cls.__name__} ({e})"
            ) from e
        state = dict(self.state_dict)
        if hasattr(model, "encoder") and "nope_pl_encoder" in self.extra:
            from nope_pl.lit.frozen import fill_encoder_weights

            try:  # the encoder is referenced by fingerprint, not stored
                fill_encoder_weights(model, {"state_dict": state, **self.extra})
            except CheckpointError as e:
                raise CheckpointError(f"{self.path}: {str(e).removeprefix('checkpoint: ')}") from e
        try:
            model.load_state_dict(state, strict=True)
        except RuntimeError as e:
            first = str(e).strip().splitlines()[0]
            raise CheckpointError(
                f"checkpoint {self.path}: weights do not fit the {cls.__name__} its "
                f"hyperparameters describe ({first})"
            ) from e
        return model.eval()


def read_checkpoint(path: str | Path, option: str = "checkpoint") -> Checkpoint:
    """Read a checkpoint file once, refusing anything but tensors and plain types.

    Args:
        path: the ``.ckpt`` file, or the name of a model shipped in the package
            (``nope_protocol``, ``nope_general``: :mod:`nope_pl.inference.shipped`).
        option: how the caller names the file in messages (e.g. ``"--ckpt"``).

    Raises:
        CheckpointError: missing, unreadable, unsafe (needs code to load) or not a checkpoint.
    """
    from nope_pl.inference.shipped import is_shipped, read_shipped, shipped_names

    if is_shipped(path):
        return read_shipped(str(path))
    path = Path(path)
    if not path.is_file():
        names = shipped_names()
        hint = f" (shipped models: {', '.join(names)})" if names and "/" not in str(path) else ""
        raise CheckpointError(f"{option} {path}: checkpoint not found{hint}")
    with path.open("rb") as f:
        magic = f.read(2)
    if magic not in (b"PK", b"\x80\x02"):  # torch.save's zip archive, or its legacy pickle
        raise CheckpointError(f"{option} {path}: not a readable checkpoint (not a file written "
                              "by torch.save / Lightning)")
    try:
        raw = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        lines = [line.strip() for line in str(e).splitlines() if line.strip()]
        culprit = next((line for line in lines if "GLOBAL" in line or "global" in line), None)
        if culprit is None:  # not a pickle of ours at all (text, garbage, another format)
            detail = next((line for line in lines if "Unsupported" in line), lines[-1] if lines else "")
            raise CheckpointError(f"{option} {path}: not a readable checkpoint ({detail})") from e
        raise CheckpointError(
            f"{option} {path}: refused, reading it would run code stored in the file "
            f"({culprit}); nope_pl loads checkpoints with weights_only=True"
        ) from e
    except Exception as e:  # truncated, not a zip/pickle, a directory...
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        raise CheckpointError(f"{option} {path}: not a readable checkpoint ({first})") from e
    if not isinstance(raw, dict) or not isinstance(raw.get("state_dict"), dict):
        raise CheckpointError(
            f"{option} {path}: not a Lightning checkpoint (no 'state_dict' entry)"
        )
    hparams = raw.get("hyper_parameters") or {}
    dm_hparams = raw.get("datamodule_hyper_parameters") or {}
    known = {"state_dict", "hyper_parameters", "datamodule_hyper_parameters", CLASS_KEY, "global_step"}
    return Checkpoint(
        path=path,
        class_path=raw.get(CLASS_KEY),
        hyper_parameters=dict(hparams),
        datamodule_hyper_parameters=dict(dm_hparams),
        state_dict=raw["state_dict"],
        global_step=raw.get("global_step"),
        extra={k: v for k, v in raw.items() if k not in known},
    )


def load_pose_module(
    checkpoint: str | Path | Checkpoint,
    map_location: str | torch.device = "cpu",
    option: str = "--ckpt",
    **overrides: Any,
):
    """Any of the project's pose models (NOPE, PIZZA, prior baselines) from its checkpoint.

    Returns the :class:`~nope_pl.lit.base.PoseModule` in eval mode on
    ``map_location``; ``overrides`` replace stored constructor arguments.
    """
    from nope_pl.lit.base import PoseModule

    ckpt = checkpoint if isinstance(checkpoint, Checkpoint) else read_checkpoint(checkpoint, option)
    return ckpt.build(PoseModule, **overrides).to(map_location)


def eval_datamodule_for_checkpoint(
    model,
    checkpoint: str | Path | Checkpoint,
    split: str,
    data_root: str | None = None,
    batch_size: int = 125,
    device: str | torch.device = "cpu",
):
    """The evaluation :class:`~nope_pl.data.datamodule.PairDataModule` a checkpoint was trained
    with (its recorded root and image size), serving pixels, set up for ``split`` alone.

    ``data_root`` overrides the recorded root. Models with a latent cache (NOPE) get it
    attached, so references are encoded once. Raises a ``NopeError`` naming what is missing.
    """
    from nope_pl.data.datamodule import PairDataModule
    from nope_pl.data.dataset import DatasetError

    ckpt = checkpoint if isinstance(checkpoint, Checkpoint) else read_checkpoint(checkpoint)
    root = data_root or ckpt.data_root
    if root is None:
        raise CheckpointError(f"--data-root is required: checkpoint {ckpt.path} does not record its dataset")
    dm = PairDataModule(root=root, image_size=ckpt.image_size or 64, eval_splits=[split],
                        eval_batch_size=batch_size, serve_images=True)
    dm.setup("test")
    if split not in dm.splits:
        raise DatasetError(f"--split {split!r}: not found under {root}")
    if hasattr(model, "encoder") and getattr(model, "use_latent_cache", False):
        # the flipped views too where the model reads them (cached once, like the views)
        mirrored = bool(getattr(model, "reads_mirror", lambda stage: False)("test"))
        dm.attach_latents(model.encoder, device=device, mirrored=mirrored)
    return dm
