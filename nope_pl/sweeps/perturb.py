"""One evaluation loop for every query perturbation sweep (occlusion, photo degradations).

A *variant* maps a batch (pixels served) and its per-query sample ids to the perturbed batch:
new query pixels, and new ground truth where the perturbation moves the camera (a roll). The
references are never perturbed, so NOPE's template banks are predicted once per batch and
matched against every variant's queries; every model sees the same perturbed queries, since a
variant's randomness is seeded by the sample id alone.

A sweep of one model can take an hour on a CPU: given a :class:`SweepProgress`, the loop writes
each finished batch's errors to a progress file (atomically) and a re-run of the same sweep
skips the batches already there; the file's name is a digest of everything that decides the
figures (the model's weights and ranking, the split, the batches, the variants and the
caller's settings), so a changed sweep starts afresh instead of mixing figures.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import torch

from nope_pl.atomic import atomic_path
from nope_pl.data.batch import PairBatch
from nope_pl.data.datamodule import PairDataModule
from nope_pl.data.occlusion import occlusion_sample_ids
from nope_pl.lit.base import PoseModule
from nope_pl.metrics import PoseErrorMetric, PoseErrorResult
from nope_pl.models.encoder import update_with_weights
from nope_pl.progress import progress_iter

__all__ = ["QueryVariant", "SweepProgress", "evaluate_query_variants"]

#: (batch with pixels, (B,) sample ids of its query images) -> the perturbed batch
QueryVariant = Callable[[PairBatch, torch.Tensor], PairBatch]


@dataclass
class SweepProgress:
    """Where a sweep keeps its per-batch progress. ``files`` lists the progress files written,
    for :meth:`clear` once the sweep's own outputs are on disk."""

    directory: Path
    files: list[Path] = field(default_factory=list)

    def clear(self) -> None:
        for f in self.files:
            f.unlink(missing_ok=True)
        if self.directory.is_dir() and not any(self.directory.iterdir()):
            self.directory.rmdir()


def _progress_file(progress: SweepProgress, model: PoseModule, desc: str, split: str,
                   variants: Mapping[object, QueryVariant], settings: Mapping[str, object],
                   loader) -> Path:
    options = model.evaluation_options() if hasattr(model, "evaluation_options") else {}
    weights = hashlib.sha1()
    update_with_weights(weights, model.state_dict())
    identity = {"desc": desc, "split": split, "variants": [repr(k) for k in variants],
                "batches": len(loader), "batch_size": loader.batch_size,
                "settings": dict(settings), "evaluation": options,
                "weights": weights.hexdigest(), "class": type(model).__name__}
    digest = hashlib.sha1(json.dumps(identity, sort_keys=True, default=str).encode()).hexdigest()[:16]
    slug = desc.replace(" ", "_")
    return progress.directory / f"{slug}-{type(model).__name__}-{digest}.pt"


@torch.inference_mode()
def evaluate_query_variants(
    model: PoseModule,
    datamodule: PairDataModule,
    split: str,
    variants: Mapping[object, QueryVariant],
    device: str | torch.device = "cpu",
    desc: str = "sweep",
    progress: SweepProgress | None = None,
    settings: Mapping[str, object] | None = None,
) -> dict[object, PoseErrorResult]:
    """Top-1 errors of ``model`` on ``split`` for every variant (keyed as ``variants``).

    ``progress``: resume from (and write) a per-batch progress file (module docstring);
    ``settings``: what the variants capture that the loop cannot see (seed, degraded side,
    ...; JSON-able), part of that file's name."""
    model = model.to(device).eval()
    keys = list(variants)
    metrics = {key: PoseErrorMetric(datamodule.split_categories(split), topk=(1,),
                                    thresholds_deg=(15.0, 30.0))
               for key in keys}
    lookup = datamodule.category_lookup(split)
    setting = model.eval_settings("test")[0]
    loader = datamodule.eval_dataloader(split)
    done: dict = {"batches": 0, "category": [], "errors": [[] for _ in keys]}
    path = None
    if progress is not None:
        path = _progress_file(progress, model, desc, split, variants, settings or {}, loader)
        progress.files.append(path)
        if path.exists():
            done = torch.load(path, map_location="cpu", weights_only=True)
            print(f"{desc} {type(model).__name__}: resuming after batch {done['batches']}/"
                  f"{len(loader)} ({path})", flush=True)
            for key, errors in zip(keys, done["errors"], strict=True):
                for cats, err in zip(done["category"], errors, strict=True):
                    metrics[key].update(err, cats)
    for i, batch in enumerate(progress_iter(loader, desc=f"{desc} {type(model).__name__}", unit="batch")):
        if i < done["batches"]:
            continue
        batch = batch.to(device)
        if batch.query_image is None:
            raise ValueError(f"{desc}: the datamodule serves no pixels (serve_images=True needed)")
        ids = occlusion_sample_ids(batch.object_idx, batch.view_idx[:, 1])
        cats = lookup[batch.category_idx.cpu()]
        done["category"].append(cats)
        for j, (key, variant) in enumerate(variants.items()):
            perturbed = variant(batch, ids)
            prediction = model.predict_topk(perturbed, 1, setting)
            errors = model.errors_deg(perturbed, prediction)[:, :1].cpu()
            metrics[key].update(errors, cats)
            done["errors"][j].append(errors)
        done["batches"] = i + 1
        if path is not None:
            with atomic_path(path) as tmp:
                torch.save(done, tmp)
    return {key: m.compute() for key, m in metrics.items()}
