"""torchmetrics wrapper: per-sample pose errors -> per-category median and accuracy, top-k.

The class only declares state; the maths is in :mod:`nope_pl.metrics.functional`. Every
sample's best-of-k error and category index are kept (``dist_reduce_fx="cat"``), so under DDP
``compute()`` sees exactly the union of all processes' samples: the median is the true median
of the whole evaluation set, not a mean of per-batch or per-process medians. (torchmetrics
pads uneven shards for the all-gather and trims the padding off again; use an unrepeated
sampler so that Lightning does not add duplicate samples.)

Conventions of the result:

- errors in degrees; median = mean of the two middle values for an even count
  (``numpy.median``; :func:`~nope_pl.metrics.functional.median_error_deg`);
- accuracy in PERCENT of samples with error ``<= threshold`` (inclusive);
- a category without samples has ``count == 0`` and NaN median/accuracies; it is left out of
  the mean over categories and, by default, out of :meth:`PoseErrorResult.to_flat_dict`;
- ``overall`` pools all samples; ``category_mean`` averages the per-category figures over the
  non-empty categories (how the paper reports "mean" over categories).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import torch
from torchmetrics import Metric
from torchmetrics.utilities import dim_zero_cat

from nope_pl.metrics.functional import accuracy_pct, median_error_deg, topk_errors

__all__ = ["FLIP_THRESHOLD_DEG", "PoseErrorMetric", "PoseErrorResult", "ErrorStats"]


@dataclass
class ErrorStats:
    """Summary of one set of errors (one category, or all, for one top-k).

    (Not frozen: torchmetrics maps over the result of ``compute`` and rejects frozen dataclasses.)
    """

    count: int  # number of samples (for ``category_mean``: samples of the averaged categories)
    median_deg: float  # NaN when count == 0
    acc_pct: dict[float, float]  # threshold_deg -> percent of errors <= threshold_deg
    #: percent of errors >= FLIP_THRESHOLD_DEG: answers close to the opposite view (front/back)
    flip_pct: float = field(default=math.nan, compare=False)


#: an error at least this large counts as a flip (the answer faces the other way)
FLIP_THRESHOLD_DEG = 150.0


@dataclass
class PoseErrorResult:
    """What :meth:`PoseErrorMetric.compute` returns. Dicts are keyed by top-k then category."""

    topk: tuple[int, ...]
    thresholds_deg: tuple[float, ...]
    per_category: dict[str, dict[int, ErrorStats]]  # category name -> k -> stats
    overall: dict[int, ErrorStats]  # k -> stats over all samples pooled
    category_mean: dict[int, ErrorStats]  # k -> mean of the non-empty categories' stats

    def to_flat_dict(self, prefix: str = "", include_empty: bool = False) -> dict[str, float]:
        """Flat ``{"bottle/top1/median": ..., "bottle/top1/acc30": ..., "mean/top1/acc30": ...}``.

        Groups are the category names, ``"overall"`` and ``"mean"``; median in degrees,
        accuracies in percent, and for top-1 the flips (``top1/flip150``, percent of errors of
        ``FLIP_THRESHOLD_DEG`` or more). Empty categories (NaN) are left out unless
        ``include_empty``.
        """
        groups = {**self.per_category, "overall": self.overall, "mean": self.category_mean}
        out: dict[str, float] = {}
        for group, by_k in groups.items():
            for k, stats in by_k.items():
                if stats.count == 0 and not include_empty:
                    continue
                key = f"{prefix}{group}/top{k}"
                out[f"{key}/median"] = stats.median_deg
                for threshold, acc in stats.acc_pct.items():
                    out[f"{key}/acc{_format_threshold(threshold)}"] = acc
                if k == 1:
                    out[f"{key}/flip{FLIP_THRESHOLD_DEG:g}"] = stats.flip_pct
        return out


def _format_threshold(threshold_deg: float) -> str:
    """15.0 -> "15", 22.5 -> "22.5"."""
    return f"{threshold_deg:g}"


class PoseErrorMetric(Metric):
    """Accumulates per-sample rotation errors of ranked candidates; reports median and accuracy.

    Args:
        category_names: names of the categories, indexed by ``category_idx``.
        topk: the k of the best-of-k errors to report (top-1 = first candidate).
        thresholds_deg: accuracy thresholds in degrees (inclusive).

    Example::

        metric = PoseErrorMetric(["bottle", "mug"], topk=(1, 3), thresholds_deg=(15, 30))
        metric.update(errors_deg, batch.category_idx)   # errors_deg: (B, K) with K >= 3
        metric.compute().to_flat_dict()  # {"bottle/top1/median": ..., "mug/top3/acc30": ...}
    """

    is_differentiable = False
    higher_is_better = None
    full_state_update = False

    def __init__(
        self,
        category_names: Sequence[str],
        topk: Sequence[int] = (1, 3, 5),
        thresholds_deg: Sequence[float] = (15.0, 30.0),
        **kwargs,
    ) -> None:
        super().__init__(**kwargs)
        if len(category_names) == 0 or len(set(category_names)) != len(category_names):
            raise ValueError(f"category_names must be non-empty and unique, got {category_names}")
        if len(topk) == 0 or any(k < 1 for k in topk) or len(set(topk)) != len(topk):
            raise ValueError(f"topk must be distinct positive integers, got {topk}")
        if len(thresholds_deg) == 0:
            raise ValueError("thresholds_deg must not be empty")
        self.category_names = list(category_names)
        self.topk = tuple(int(k) for k in topk)
        self.thresholds_deg = tuple(float(t) for t in thresholds_deg)
        # All states are 1-D and stored in the metric's dtype (category indices too): on a
        # process without any update, torchmetrics gathers an empty tensor of ``self.dtype``
        # in place of a list state, and all_gather needs the same dtype on every process.
        self.add_state("category_idx", default=[], dist_reduce_fx="cat")
        for k in self.topk:
            self.add_state(f"error_top{k}_deg", default=[], dist_reduce_fx="cat")

    def update(self, errors_deg: torch.Tensor, category_idx: torch.Tensor) -> None:
        """Add a batch.

        Args:
            errors_deg: (B, K) errors of K candidates ranked best first, in degrees
                (``K >= max(topk)``); (B,) is accepted as K = 1.
            category_idx: (B,) long index into ``category_names``.
        """
        if errors_deg.dim() == 1:
            errors_deg = errors_deg.unsqueeze(1)
        if errors_deg.dim() != 2 or tuple(category_idx.shape) != (errors_deg.shape[0],):
            raise ValueError(
                f"expected errors_deg (B, K) and category_idx (B,), got "
                f"{tuple(errors_deg.shape)} and {tuple(category_idx.shape)}"
            )
        best = topk_errors(errors_deg.detach(), self.topk)  # raises if K < max(topk)
        self.category_idx.append(category_idx.detach().to(self.dtype))
        for k, err in best.items():
            getattr(self, f"error_top{k}_deg").append(err.to(self.dtype))

    def compute(self) -> PoseErrorResult:
        category_idx = _cat(self.category_idx, self.dtype, self.device).long()  # (N,)
        n_cat = len(self.category_names)
        if bool(((category_idx < 0) | (category_idx >= n_cat)).any()):
            raise ValueError(f"category_idx out of range 0..{n_cat - 1}")
        per_category: dict[str, dict[int, ErrorStats]] = {c: {} for c in self.category_names}
        overall: dict[int, ErrorStats] = {}
        category_mean: dict[int, ErrorStats] = {}
        for k in self.topk:
            errors = _cat(getattr(self, f"error_top{k}_deg"), self.dtype, self.device)  # (N,)
            overall[k] = self._stats(errors)
            for c, name in enumerate(self.category_names):
                per_category[name][k] = self._stats(errors[category_idx == c])
            category_mean[k] = self._mean_stats([per_category[c][k] for c in self.category_names])
        return PoseErrorResult(
            topk=self.topk,
            thresholds_deg=self.thresholds_deg,
            per_category=per_category,
            overall=overall,
            category_mean=category_mean,
        )

    def _stats(self, errors_deg: torch.Tensor) -> ErrorStats:
        return ErrorStats(
            count=errors_deg.numel(),
            median_deg=float(median_error_deg(errors_deg)),
            acc_pct={t: float(accuracy_pct(errors_deg, t)) for t in self.thresholds_deg},
            flip_pct=(float((errors_deg >= FLIP_THRESHOLD_DEG).float().mean() * 100)
                      if errors_deg.numel() else math.nan),
        )

    def _mean_stats(self, stats: list[ErrorStats]) -> ErrorStats:
        present = [s for s in stats if s.count > 0]
        if not present:
            return ErrorStats(0, math.nan, {t: math.nan for t in self.thresholds_deg})
        return ErrorStats(
            count=sum(s.count for s in present),
            median_deg=sum(s.median_deg for s in present) / len(present),
            acc_pct={
                t: sum(s.acc_pct[t] for s in present) / len(present) for t in self.thresholds_deg
            },
            flip_pct=sum(s.flip_pct for s in present) / len(present),
        )


def _cat(state: list[torch.Tensor] | torch.Tensor, dtype, device) -> torch.Tensor:
    """A list state (local) or gathered tensor (after sync) as one (N,) tensor."""
    if isinstance(state, list) and len(state) == 0:
        return torch.empty(0, dtype=dtype, device=device)
    return dim_zero_cat(state)
