"""One evaluation pass, many ways of reading it: template settings x the query's elevation.

A *reading* of a NOPE model is a template setting whose directions have the object's up
(``benchmark``: the reference pose known; ``reference_frame_hint``: the true reference
elevation; ``reference_frame_estimated``: the elevation head's mean;
``reference_frame_marginal``: three hypotheses from the head) and whether the query's own
estimated elevation weighs the templates (``query_elevation_prior``, its stated std scaled by
``query_std_scale``). The banks depend on the setting alone, so for every batch they are
predicted once per setting and each reading of that setting re-scores them
(:meth:`~nope_pl.lit.nope.NopeModule.reference_banks` keeps the last batch's banks); readings
of one setting therefore cost little more than one.

No-image baselines (:class:`~nope_pl.lit.prior.PriorBaselineModule`) are scored on the same
pairs in the same pass, so every figure stands beside them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import torch

from nope_pl.data.datamodule import PairDataModule
from nope_pl.lit.base import PoseModule
from nope_pl.lit.nope import _QUERY_PRIOR  # the settings the query's elevation can weigh
from nope_pl.metrics import PoseErrorMetric, PoseErrorResult
from nope_pl.progress import progress_iter

__all__ = ["Reading", "evaluate_readings"]

_SHORT = {"benchmark": "benchmark", "reference_frame_hint": "hint", "reference_frame_estimated": "estimated",
          "reference_frame_marginal": "marginal"}


@dataclass(frozen=True)
class Reading:
    """A template ``setting`` and the query's elevation evidence (None: not used)."""

    setting: str
    query_std_scale: float | None = None

    def __post_init__(self) -> None:
        if self.setting not in _QUERY_PRIOR:
            raise ValueError(f"reading setting {self.setting!r}: one of {', '.join(_QUERY_PRIOR)}")
        if self.query_std_scale is not None and not self.query_std_scale > 0:
            raise ValueError(f"reading query_std_scale {self.query_std_scale}: must be positive")

    @property
    def name(self) -> str:
        """``hint``, ``marginal+query``, ``marginal+query x1.93`` ..."""
        base = _SHORT[self.setting]
        if self.query_std_scale is None:
            return base
        return base + "+query" + ("" if self.query_std_scale == 1.0 else f" x{self.query_std_scale:g}")


@torch.inference_mode()
def evaluate_readings(
    model,
    datamodule: PairDataModule,
    split: str,
    readings: Sequence[Reading],
    baselines: Mapping[str, PoseModule] | None = None,
    topk: tuple[int, ...] = (1, 3, 5),
    device: str | torch.device = "cpu",
    desc: str = "readings",
) -> dict[str, PoseErrorResult]:
    """Errors of every reading of ``model`` (a :class:`~nope_pl.lit.nope.NopeModule` with an
    elevation head) and of every baseline on the pairs of ``split`` of ``datamodule`` (set up,
    latents attached), keyed by name. The model's query-elevation options are restored
    afterwards.
    """
    names = [r.name for r in readings]
    if len(set(names)) != len(names):
        raise ValueError(f"readings {names}: each must be different")
    baselines = dict(baselines or {})
    if set(baselines) & set(names):
        raise ValueError(f"baseline names {sorted(set(baselines) & set(names))} clash with readings")
    if model.elevation_head is None:
        raise ValueError("evaluate_readings: the model has no elevation_head")
    model = model.to(device).eval()
    categories = datamodule.split_categories(split)
    category_lookup = datamodule.category_lookup(split)
    loader = datamodule.eval_dataloader(split)
    metrics = {name: PoseErrorMetric(categories, topk=topk, thresholds_deg=(15.0, 30.0))
               for name in [*names, *baselines]}
    # grouped by setting: a setting's banks are predicted once per batch, then re-scored
    ordered = sorted(readings, key=lambda r: _QUERY_PRIOR.index(r.setting))
    saved = (model.query_elevation_prior, model.query_elevation_std_scale)
    k = max(topk)
    try:
        for batch in progress_iter(loader, desc=f"{desc} {type(model).__name__}", unit="batch"):
            batch = batch.to(device)
            cats = category_lookup[batch.category_idx.cpu()]
            for reading in ordered:
                model.query_elevation_prior = reading.query_std_scale is not None
                model.query_elevation_std_scale = reading.query_std_scale or 1.0
                errors = model.errors_deg(batch, model.predict_topk(batch, k, reading.setting))
                metrics[reading.name].update(errors.cpu(), cats)
            for name, baseline in baselines.items():
                errors = baseline.errors_deg(batch, baseline.predict_topk(batch, k, "benchmark"))
                metrics[name].update(errors.cpu(), cats)
    finally:
        model.query_elevation_prior, model.query_elevation_std_scale = saved
    return {name: m.compute() for name, m in metrics.items()}
