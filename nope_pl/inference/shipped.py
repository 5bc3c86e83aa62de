"""Models shipped inside the package, loaded by name (``nope_protocol``, ``nope_general``).

A shipped model is a folder ``nope_pl/assets/models/<name>/``:

- ``weights.safetensors``: the trainable weights in float16 (safetensors cannot hold code);
- ``model.json``: the LightningModule's class and hyperparameters, the DataModule's, the
  frozen encoder it needs (source and fingerprint: the encoder is not stored), the training
  step, the recipe (config files and command that reproduce it) and its measured figures;
- ``eval.yaml``: the config ``python -m nope_pl test --ckpt_path <name>`` uses when no
  ``--config`` is given (the evaluation data it renders when missing, the trainer);
- ``table1.md``: the Table 1 measured with these float16 weights.

:func:`nope_pl.inference.checkpoint.read_checkpoint` accepts a shipped name wherever it takes
a checkpoint file, so ``pose --ckpt nope_protocol``, ``sweep``, ``NopePoseEstimator`` and
``test --ckpt_path nope_protocol`` all read it the same way. Lightning itself needs a file for
``trainer.test(ckpt_path=...)``: :func:`materialize` writes one once into the user's cache.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import torch

from nope_pl.errors import CheckpointError

__all__ = [
    "DEFAULT_MODEL",
    "MODELS_DIR",
    "export_shipped_model",
    "is_shipped",
    "PINNED_SUBSET",
    "eval_config",
    "materialize",
    "pinned_subset_figures",
    "read_shipped",
    "shipped_dir",
    "shipped_names",
]

MODELS_DIR = Path(__file__).parents[1] / "assets" / "models"
#: the model ``pose`` and :class:`~nope_pl.inference.nope.NopePoseEstimator` use when no
#: checkpoint is given: trained for users on every category the project can make
DEFAULT_MODEL = "nope_general"
_WEIGHTS, _META, _EVAL = "weights.safetensors", "model.json", "eval.yaml"
#: the most a shipped model may weigh (the package is installed by everyone)
MAX_BYTES = 20 * 1024 * 1024


def shipped_names() -> list[str]:
    """Names of the models in ``nope_pl/assets/models`` (folders with weights and metadata)."""
    if not MODELS_DIR.is_dir():
        return []
    return sorted(p.name for p in MODELS_DIR.iterdir()
                  if (p / _WEIGHTS).is_file() and (p / _META).is_file())


def is_shipped(name: str | Path) -> bool:
    """True if ``name`` is a shipped model's name (and not an existing file of that name)."""
    text = str(name)
    return "/" not in text and not Path(text).exists() and text in shipped_names()


def shipped_dir(name: str) -> Path:
    if name not in shipped_names():
        known = ", ".join(shipped_names()) or "none"
        raise CheckpointError(f"shipped model {name!r}: not in this package (shipped: {known})")
    return MODELS_DIR / name


def _meta(name: str) -> dict[str, Any]:
    return json.loads((shipped_dir(name) / _META).read_text())


def read_shipped(name: str):
    """The shipped model as a :class:`~nope_pl.inference.checkpoint.Checkpoint` (float32 weights)."""
    from safetensors.torch import load_file

    from nope_pl.inference.checkpoint import CLASS_KEY, Checkpoint

    folder = shipped_dir(name)
    meta = _meta(name)
    state = {k: v.float() for k, v in load_file(str(folder / _WEIGHTS)).items()}
    return Checkpoint(
        path=folder,
        class_path=meta[CLASS_KEY],
        hyper_parameters=meta["hyper_parameters"],
        datamodule_hyper_parameters=meta.get("datamodule_hyper_parameters", {}),
        state_dict=state,
        global_step=meta.get("global_step"),
        extra={k: v for k, v in meta.items() if k == "nope_pl_encoder"},
    )


def eval_config(name: str) -> Path:
    """The evaluation config shipped with the model (``test --ckpt_path <name>``)."""
    path = shipped_dir(name) / _EVAL
    if not path.is_file():
        raise CheckpointError(f"shipped model {name!r}: no {_EVAL} (pass --config)")
    return path


def _cache_root() -> Path:
    base = os.environ.get("NOPE_PL_CACHE") or os.environ.get("XDG_CACHE_HOME")
    return Path(base) / "nope_pl" if base else Path.home() / ".cache" / "nope_pl"


def materialize(name: str) -> Path:
    """A Lightning checkpoint file of the shipped model, written once into the user cache.

    Its name carries the weights' hash, so a newer package version writes a new file instead
    of reusing a stale one. Only the weights, hyperparameters and encoder reference are in it
    (no optimizer: it is for evaluation and as an initialisation).
    """
    from nope_pl.atomic import atomic_path
    from nope_pl.inference.checkpoint import CLASS_KEY

    folder = shipped_dir(name)
    digest = hashlib.sha256((folder / _WEIGHTS).read_bytes()).hexdigest()[:12]
    out = _cache_root() / "models" / f"{name}-{digest}.ckpt"
    if out.is_file():
        return out
    ckpt = read_shipped(name)
    meta = _meta(name)
    payload = {
        "state_dict": ckpt.state_dict,
        "hyper_parameters": ckpt.hyper_parameters,
        "datamodule_hyper_parameters": ckpt.datamodule_hyper_parameters,
        "global_step": ckpt.global_step or 0,
        "epoch": 0,
        "pytorch-lightning_version": meta.get("pytorch-lightning_version", "2.6.0"),
        CLASS_KEY: meta[CLASS_KEY],
        **ckpt.extra,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        torch.save(payload, tmp)
    return out


def export_shipped_model(
    checkpoint: str | Path,
    name: str,
    recipe: dict[str, Any],
    eval_yaml: str,
    figures: dict[str, Any] | None = None,
    table1_md: str | None = None,
    out_dir: Path | None = None,
    hyper_parameter_overrides: dict[str, Any] | None = None,
) -> Path:
    """Write a checkpoint as a shipped model folder (float16 weights + metadata).

    Args:
        checkpoint: a ``.ckpt`` of a NOPE (or other nope_pl) model.
        name: the folder name and the name users type (``--ckpt nope_protocol``).
        recipe: how it was trained: ``{"configs": [...], "command": "...", ...}``.
        eval_yaml: text of the evaluation config written as ``eval.yaml``.
        figures: measured figures to record in ``model.json`` (e.g. Table 1 means).
        table1_md: the Table 1 measured with the float16 weights, written as ``table1.md``.
        out_dir: where to write (default ``nope_pl/assets/models/<name>``).
        hyper_parameter_overrides: stored hyperparameters to replace, e.g. the shipped
            elevation head the model is paired with (``{"elevation_head": "general"}``).
    """
    from safetensors.torch import save_file

    from nope_pl.atomic import atomic_path, atomic_write_json, atomic_write_text
    from nope_pl.inference.checkpoint import CLASS_KEY, read_checkpoint

    ckpt = read_checkpoint(checkpoint)
    if ckpt.class_path is None:
        raise CheckpointError(f"{checkpoint}: not a nope_pl checkpoint (no {CLASS_KEY!r})")
    state = {k: v.detach().to(torch.float16).contiguous()
             for k, v in ckpt.state_dict.items() if not k.startswith("encoder.")}
    out = Path(out_dir) if out_dir is not None else MODELS_DIR / name
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / _WEIGHTS) as tmp:
        save_file(state, str(tmp))
    size = (out / _WEIGHTS).stat().st_size
    if size > MAX_BYTES:
        raise CheckpointError(f"shipped model {name}: {size / 2**20:.1f} MiB of weights, over the "
                              f"{MAX_BYTES / 2**20:.0f} MiB a shipped model may have")
    hp = {k: (list(v) if isinstance(v, tuple) else v) for k, v in ckpt.hyper_parameters.items()}
    hp.update(hyper_parameter_overrides or {})
    atomic_write_json(out / _META, {
        "name": name,
        CLASS_KEY: ckpt.class_path,
        "hyper_parameters": hp,
        "datamodule_hyper_parameters": ckpt.datamodule_hyper_parameters,
        "nope_pl_encoder": ckpt.extra.get("nope_pl_encoder"),
        "global_step": ckpt.global_step,
        "weights_dtype": "float16",
        "weights_bytes": size,
        "exported_from": str(checkpoint),
        "recipe": recipe,
        "figures": figures or {},
    })
    atomic_write_text(out / _EVAL, eval_yaml)
    if table1_md is not None:
        atomic_write_text(out / "table1.md", table1_md)
    return out


#: the pinned subset of a shipped model's Table 1 (tests/inference/test_shipped.py): the first
#: unseen object of each of the 10 unseen categories, 25 pairs each, 337 templates
PINNED_SUBSET = {"objects_per_category": {"unseen": 1}, "image_size": 64, "seed": 0,
                 "template_level": 2, "setting": "benchmark", "split": "unseen"}


def pinned_subset_figures(name: str, root: str | Path, workers: int = 1,
                          two_way: int | None = None, mirror_pair: bool | None = None) -> dict[str, Any]:
    """Table 1 of a shipped model on :data:`PINNED_SUBSET`, rendered into ``root`` if missing,
    ranked with ``two_way`` and ``mirror_pair`` (None: ``test``'s defaults,
    :data:`~nope_pl.retrieval.two_way.DEFAULT_TWO_WAY`, ``DEFAULT_MIRROR_PAIR``).

    Returns ``{"subset": {**PINNED_SUBSET, "two_way": ..., "mirror_pair": ...}, "top1_acc30": {category: %},
    "top1_correct30": {category: pairs}, "pairs": {category: pairs}}``: small enough to pin,
    large enough to catch a model that loads but predicts differently.
    """
    import lightning.pytorch as pl

    from nope_pl.data.datamodule import PairDataModule, RenderSpec
    from nope_pl.inference.checkpoint import read_checkpoint
    from nope_pl.lit.callbacks import ResultsWriter
    from nope_pl.lit.nope import NopeModule

    spec = PINNED_SUBSET
    root = Path(root)
    ranking = {key: value for key, value in (("two_way", two_way), ("mirror_pair", mirror_pair))
               if value is not None}
    model = read_checkpoint(name).build(NopeModule, test_template_level=spec["template_level"],
                                        test_settings=[spec["setting"]], chunk_size=256, **ranking)
    dm = PairDataModule(
        root=str(root), image_size=spec["image_size"], eval_splits=[spec["split"]],
        eval_batch_size=125, serve_images=False,
        render=RenderSpec(objects_per_category=dict(spec["objects_per_category"]),
                          image_size=spec["image_size"], seed=spec["seed"], workers=workers),
    )
    out = root / "results"
    trainer = pl.Trainer(accelerator="cpu", devices=1, logger=False, enable_progress_bar=False,
                         enable_model_summary=False, default_root_dir=out,
                         callbacks=[ResultsWriter()])
    trainer.test(model, dm, verbose=False)
    table = json.loads((out / "results.json").read_text())["settings"][spec["setting"]][spec["split"]]
    cats = sorted(k for k in table if k not in ("overall", "mean"))
    top1 = {c: table[c]["top1"] for c in cats}
    return {
        "subset": {**spec, "two_way": model.two_way, "mirror_pair": model.mirror_pair},
        "top1_acc30": {c: s["acc30"] for c, s in top1.items()},
        "top1_correct30": {c: round(s["acc30"] * s["count"] / 100) for c, s in top1.items()},
        "pairs": {c: s["count"] for c, s in top1.items()},
    }
