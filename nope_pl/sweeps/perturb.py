"""One evaluation loop for every query perturbation sweep (occlusion, photo degradations).

A *variant* maps a batch (pixels served) and its per-query sample ids to the perturbed batch:
new query pixels, and new ground truth where the perturbation moves the camera (a roll). The
references are never perturbed, so NOPE's template banks are predicted once per batch and
matched against every variant's queries; every model sees the same perturbed queries, since a
variant's randomness is seeded by the sample id alone.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import torch

from nope_pl.data.batch import PairBatch
from nope_pl.data.datamodule import PairDataModule
from nope_pl.data.occlusion import occlusion_sample_ids
from nope_pl.lit.base import PoseModule
from nope_pl.metrics import PoseErrorMetric, PoseErrorResult
from nope_pl.progress import progress_iter

__all__ = ["QueryVariant", "evaluate_query_variants"]

#: (batch with pixels, (B,) sample ids of its query images) -> the perturbed batch
QueryVariant = Callable[[PairBatch, torch.Tensor], PairBatch]


@torch.inference_mode()
def evaluate_query_variants(
    model: PoseModule,
    datamodule: PairDataModule,
    split: str,
    variants: Mapping[object, QueryVariant],
    device: str | torch.device = "cpu",
    desc: str = "sweep",
) -> dict[object, PoseErrorResult]:
    """Top-1 errors of ``model`` on ``split`` for every variant (keyed as ``variants``)."""
    model = model.to(device).eval()
    metrics = {key: PoseErrorMetric(datamodule.split_categories(split), topk=(1,),
                                    thresholds_deg=(15.0, 30.0))
               for key in variants}
    lookup = datamodule.category_lookup(split)
    setting = model.eval_settings("test")[0]
    loader = datamodule.eval_dataloader(split)
    for batch in progress_iter(loader, desc=f"{desc} {type(model).__name__}", unit="batch"):
        batch = batch.to(device)
        if batch.query_image is None:
            raise ValueError(f"{desc}: the datamodule serves no pixels (serve_images=True needed)")
        ids = occlusion_sample_ids(batch.object_idx, batch.view_idx[:, 1])
        for key, variant in variants.items():
            perturbed = variant(batch, ids)
            prediction = model.predict_topk(perturbed, 1, setting)
            errors = model.errors_deg(perturbed, prediction)
            metrics[key].update(errors[:, :1].cpu(), lookup[batch.category_idx.cpu()])
    return {key: m.compute() for key, m in metrics.items()}
