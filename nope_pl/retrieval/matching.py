"""Matching a query latent against a template bank: distances, distribution, top-k.

Distance: the squared L2 distance over the WHOLE latent map (c x h x w), as in the paper,
computed as ``||q||^2 + ||t||^2 - 2 q.t`` with one batched matrix product, accumulated in
float32 and clamped at 0. ``reduction="mean"`` (the default) divides by ``D = c * h * w``, so
distances are mean squared latent differences, comparable across latent sizes.

Distribution: ``log p_n = log_softmax(-d_n / T)`` over the N templates (``log p ∝ -d``).
The temperature ``T`` has the units of the distance (mean squared latent difference with the
default reduction):

- a float: a fixed temperature. Comparable across queries, so a flat distribution really
  means "no template fits better than another"; its value depends on the encoder's latent
  scale (calibrate it on validation pairs, e.g. by the likelihood of the ground-truth template).
- ``"auto"`` (the default): per item, ``T = AUTO_TEMPERATURE_FRACTION * (median_n d - min_n d)``
  (fraction 0.1): a typical template is ``exp(-10)`` times less likely than the best one,
  whatever the encoder. This makes the SHAPE of the distribution (its modes, hence the
  ambiguity flags) informative for any encoder, but it hides how confident the match is in
  absolute terms (a query that fits nothing well gets as peaked a distribution as a clean one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch
from torch import Tensor

from nope_pl.retrieval.ambiguity import AmbiguityConfig, AmbiguitySummary, summarize_ambiguity
from nope_pl.retrieval.bank import TemplateBank

__all__ = [
    "ranked_fields",
    "AUTO_TEMPERATURE_FRACTION",
    "MatchResult",
    "Reduction",
    "Temperature",
    "gather_results",
    "log_probabilities",
    "match",
    "resolve_temperature",
    "squared_l2_distances",
]

Reduction = Literal["mean", "sum"]
Temperature = float | Literal["auto"]

#: ``"auto"`` temperature = this fraction of the gap between the median and the best distance.
AUTO_TEMPERATURE_FRACTION = 0.1


def squared_l2_distances(
    query: Tensor,
    templates: Tensor,
    reduction: Reduction = "mean",
    template_sq_norms: Tensor | None = None,
) -> Tensor:
    """Squared L2 distance between each query and each of its templates, as a batched matmul.

    Args:
        query: (B, c, h, w) (any trailing shape) query latents.
        templates: (B, N, c, h, w) template latents; a leading 1 is broadcast over the B queries.
        reduction: "mean" divides the sum over the ``D = c * h * w`` elements by D; "sum" keeps
            the plain squared norm.
        template_sq_norms: (B or 1, N) precomputed ``||t||^2`` (e.g. :attr:`TemplateBank.sq_norms`).

    Returns:
        (B, N) float32 (float64 if the inputs are) distances, >= 0.
    """
    if reduction not in ("mean", "sum"):
        raise ValueError(f"reduction must be 'mean' or 'sum', got {reduction!r}")
    B, D = query.shape[0], query[0].numel()
    N = templates.shape[1]
    if templates.shape[0] not in (1, B) or templates[0, 0].numel() != D:
        raise ValueError(
            f"templates {tuple(templates.shape)} do not match queries {tuple(query.shape)}"
        )
    acc = torch.promote_types(torch.promote_types(query.dtype, templates.dtype), torch.float32)
    q = query.reshape(B, D).to(acc)
    t = templates.reshape(templates.shape[0], N, D).to(acc)
    if template_sq_norms is None:
        template_sq_norms = (t * t).sum(-1)
    q_sq = (q * q).sum(-1, keepdim=True)  # (B, 1)
    t_sq = template_sq_norms.to(acc)  # (B or 1, N)
    if t.shape[0] == 1:
        # One bank for all queries: a single (B, D) x (D, N) product.
        dist = torch.addmm(q_sq + t_sq, q, t[0].T, alpha=-2.0)
    else:
        dist = torch.baddbmm(
            (q_sq + t_sq).unsqueeze(1), q.unsqueeze(1), t.transpose(1, 2), alpha=-2.0
        ).squeeze(1)  # (B, N)
    dist = dist.clamp_min(0.0)  # round-off can make ||q - t||^2 slightly negative
    return dist / D if reduction == "mean" else dist


def resolve_temperature(distances: Tensor, temperature: Temperature = "auto") -> Tensor:
    """(B,) temperature per item: the float itself, or the ``"auto"`` rule of the module doc."""
    B = distances.shape[0]
    if temperature == "auto":
        best = distances.amin(-1)
        gap = distances.median(-1).values - best
        # Fallbacks when more than half the templates tie with the best: use the full range,
        # then 1 (all distances equal: any temperature gives the uniform distribution).
        gap = torch.where(gap > 0, gap, distances.amax(-1) - best)
        gap = torch.where(gap > 0, gap, torch.ones_like(gap))
        return AUTO_TEMPERATURE_FRACTION * gap
    if isinstance(temperature, str) or not temperature > 0:
        raise ValueError(f"temperature must be a positive float or 'auto', got {temperature!r}")
    return torch.full((B,), float(temperature), dtype=distances.dtype, device=distances.device)


def log_probabilities(distances: Tensor, temperature: Temperature | Tensor = "auto") -> Tensor:
    """(B, N) ``log_softmax(-distances / T)`` over templates; ``T`` may be a (B,) tensor."""
    if not isinstance(temperature, Tensor):
        temperature = resolve_temperature(distances, temperature)
    shifted = distances - distances.amin(-1, keepdim=True)  # same softmax, no overflow
    return torch.log_softmax(-shifted / temperature.unsqueeze(-1), dim=-1)


@dataclass
class MatchResult:
    """Outcome of matching B queries against their template banks."""

    distances: Tensor  # (B, N) squared L2 (see ``reduction``)
    log_prob: Tensor  # (B, N) log p over templates
    prob: Tensor  # (B, N) sums to one over N
    temperature: Tensor  # (B,) temperature used
    topk_idx: Tensor  # (B, K) template indices, best first (smallest distance, or most probable with a prior)
    topk_R: Tensor  # (B, K, 3, 3) their rotations (bank.R_templates)
    topk_scores: Tensor  # (B, K) their probabilities
    R_pred: Tensor  # (B, 3, 3) top-1 rotation
    ambiguity: AmbiguitySummary

    @property
    def pred_idx(self) -> Tensor:
        """(B,) index of the top-1 template."""
        return self.topk_idx[:, 0]


def ranked_fields(
    log_prob: Tensor, topk_idx: Tensor, topk_R: Tensor, directions: Tensor,
    ambiguity: AmbiguityConfig | None = None,
) -> dict[str, Tensor | AmbiguitySummary]:
    """The :class:`MatchResult` fields that follow from a distribution ``log_prob`` (B, N) and
    its ranking (``topk_idx`` (B, K), their rotations ``topk_R`` (B, K, 3, 3)): the
    probabilities, the top-k scores, the top-1 rotation and the ambiguity summary over the
    templates' ``directions`` (N, 3) or (B, N, 3)."""
    prob = log_prob.exp()
    return dict(
        log_prob=log_prob,
        prob=prob,
        topk_idx=topk_idx,
        topk_R=topk_R,
        topk_scores=prob.gather(1, topk_idx),
        R_pred=topk_R[:, 0],
        ambiguity=summarize_ambiguity(prob, directions, ambiguity, log_prob=log_prob),
    )


def match(
    query_latent: Tensor,
    bank: TemplateBank,
    k: int = 5,
    temperature: Temperature = "auto",
    reduction: Reduction = "mean",
    ambiguity: AmbiguityConfig | None = None,
    log_prior: Tensor | None = None,
) -> MatchResult:
    """Nearest-template search of each query in its bank, with distribution and ambiguity.

    Args:
        query_latent: (B, c, h, w) encoded query images.
        bank: templates of the B references, or of one reference (B = 1) shared by all queries.
        k: number of candidates returned (clipped to N).
        temperature: see the module docstring; default ``"auto"``.
        reduction: distance normalisation, "mean" (default) or "sum"; a float temperature is in
            the same units.
        ambiguity: mode rule of :func:`nope_pl.retrieval.ambiguity.summarize_ambiguity`
            (default :class:`AmbiguityConfig()`).
        log_prior: (B, N) or (N,) log prior of each template from other evidence (e.g. the
            query's estimated elevation, :meth:`~nope_pl.models.elevation.ElevationEstimate.log_density`);
            the distribution is then the posterior ``p(j | q) ∝ exp(-d_j / T) prior_j`` (the
            temperature still from the distances alone) and top-k ranks by it.
    """
    B = query_latent.shape[0]
    if tuple(query_latent.shape[1:]) != bank.latent_shape:
        raise ValueError(
            f"query latents {tuple(query_latent.shape)} do not match the bank's {bank.latent_shape}"
        )
    if bank.batch_size not in (1, B):
        raise ValueError(f"bank holds {bank.batch_size} references for {B} queries")
    query_latent = query_latent.to(bank.latents.device)
    distances = squared_l2_distances(query_latent, bank.latents, reduction, bank.sq_norms)
    T = resolve_temperature(distances, temperature)
    log_prob = log_probabilities(distances, T)
    K = min(k, bank.num_templates)
    if log_prior is None:
        topk_idx = distances.topk(K, dim=-1, largest=False).indices  # (B, K)
    else:
        log_prob = torch.log_softmax(log_prob + log_prior.to(log_prob).expand_as(log_prob), dim=-1)
        topk_idx = log_prob.topk(K, dim=-1).indices
    directions = bank.directions
    if bank.batch_size == B:
        topk_R = bank.R_templates[torch.arange(B, device=topk_idx.device)[:, None], topk_idx]
    else:  # one shared reference
        topk_R = bank.R_templates[0][topk_idx]  # (B, K, 3, 3)
        directions = directions[0] if directions.dim() == 3 else directions
    return MatchResult(distances=distances, temperature=T,
                       **ranked_fields(log_prob, topk_idx, topk_R, directions, ambiguity))


def gather_results(parts: list[tuple[Tensor, MatchResult]], batch_size: int) -> MatchResult:
    """One :class:`MatchResult` of ``batch_size`` items from the results of disjoint groups of
    them (``(item indices, result)`` pairs, e.g. the queries of each reference's bank). The
    ambiguity's mode lists are padded to the longest (-1 / 0, as :class:`AmbiguitySummary`)."""
    if not parts:
        raise ValueError("gather_results needs at least one group")
    width = max(r.ambiguity.mode_indices.shape[1] for _, r in parts)

    def gather(values: list[Tensor], pad_to: int | None = None, fill=0) -> Tensor:
        shape = (batch_size, *values[0].shape[1:]) if pad_to is None else (batch_size, pad_to)
        out = values[0].new_full(shape, fill)
        for (idx, _), value in zip(parts, values, strict=True):
            if value.dim() == 1:
                out[idx.to(out.device)] = value
            else:
                out[idx.to(out.device), : value.shape[1]] = value
        return out

    results = [r for _, r in parts]
    amb = [r.ambiguity for r in results]
    ambiguity = AmbiguitySummary(
        entropy=gather([x.entropy for x in amb]),
        normalized_entropy=gather([x.normalized_entropy for x in amb]),
        num_modes=gather([x.num_modes for x in amb]),
        mode_indices=gather([x.mode_indices for x in amb], width, -1),
        mode_mass=gather([x.mode_mass for x in amb], width, 0),
        is_ambiguous=gather([x.is_ambiguous for x in amb]),
    )
    fields = ("distances", "log_prob", "prob", "temperature", "topk_idx", "topk_R", "topk_scores", "R_pred")
    return MatchResult(**{f: gather([getattr(r, f) for r in results]) for f in fields}, ambiguity=ambiguity)
