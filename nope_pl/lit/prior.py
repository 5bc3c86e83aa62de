"""Prior-only baselines: answers that ignore the images, evaluated like any pose model.

They are the floor of Table 1 and Table 2: a model whose Acc30 is at their level has learnt
nothing from the pixels, and a model that sits on it cannot lose accuracy to occlusion.
They have no parameters; run them with ``test`` (no checkpoint)::

    python -m nope_pl test --config configs/baselines/prior_quickstart.yaml

- ``identity``: always "no rotation" (the query camera is the reference camera).
- ``random_template``: distinct templates drawn uniformly from the benchmark grid (placed
  with the reference's true pose, as NOPE's ``benchmark`` setting), reproducible per pair
  from ``seed``, the object and the two views, whatever the batching or the number of
  processes.

For symmetric objects (the bottle) even these score well, because only the elevation counts:
compare categories, not only means.
"""

from __future__ import annotations

from typing import Literal

import torch

from nope_pl.data.batch import PairBatch
from nope_pl.lit.base import DEFAULT_MONITOR_SPLIT, PoseModule, PosePrediction
from nope_pl.retrieval import benchmark_templates

__all__ = ["PriorBaselineModule"]

PriorKind = Literal["identity", "random_template"]


class PriorBaselineModule(PoseModule):
    """A pose "model" that never looks at the images.

    Args:
        kind: ``identity`` or ``random_template`` (see the module docstring).
        template_level: icosphere level of the ``random_template`` grid (2 = 337 views).
        seed: seed of the ``random_template`` draws.
        topk / thresholds_deg / monitor_split: evaluation, see
            :class:`~nope_pl.lit.base.PoseModule`.
    """

    def __init__(
        self,
        kind: PriorKind = "identity",
        template_level: int = 2,
        seed: int = 0,
        topk: tuple[int, ...] = (1, 3, 5),
        thresholds_deg: tuple[float, ...] = (15.0, 30.0),
        monitor_split: str = DEFAULT_MONITOR_SPLIT,
    ) -> None:
        super().__init__(topk=topk, thresholds_deg=thresholds_deg, monitor_split=monitor_split)
        if kind not in ("identity", "random_template"):
            raise ValueError(f"kind must be 'identity' or 'random_template', got {kind!r}")
        self.save_hyperparameters()
        self.kind, self.template_level, self.seed = kind, template_level, seed

    def eval_settings(self, stage: str) -> list[str]:
        return [self.kind]

    def predict_topk(self, batch: PairBatch, k: int, setting: str | None = None) -> PosePrediction:
        B, device = len(batch), batch.R_ref.device
        if self.kind == "identity":
            R = torch.eye(3, device=device).expand(B, k, 3, 3)
            return PosePrediction(R_topk=R, scores=torch.zeros(B, k, device=device))
        templates = benchmark_templates(batch.R_ref.float().cpu(), self.template_level).R_templates
        N = templates.shape[1]
        if k > N:
            raise ValueError(f"top-{k} asked of a {N}-template grid")
        picks = []
        for obj, (v_ref, v_query) in zip(batch.object_idx.tolist(), batch.view_idx.tolist(), strict=True):
            gen = torch.Generator().manual_seed(((self.seed * 1_000_003 + obj) * 101 + v_ref) * 101 + v_query)
            picks.append(torch.randperm(N, generator=gen)[:k])
        idx = torch.stack(picks)  # (B, k)
        R = torch.gather(templates, 1, idx[..., None, None].expand(-1, -1, 3, 3)).to(device)
        return PosePrediction(R_topk=R, scores=torch.zeros(B, k, device=device))

    def training_step(self, batch: PairBatch, batch_idx: int) -> None:
        raise RuntimeError(
            "PriorBaselineModule has nothing to train: evaluate it with "
            "`python -m nope_pl test --config configs/baselines/prior_quickstart.yaml`"
        )

    def configure_optimizers(self):
        return None
