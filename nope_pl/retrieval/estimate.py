"""Pose estimation for batches of (reference, query) pairs: one bank per distinct reference.

Evaluation batches hold several queries of the same reference (the paper's 5 x 5 protocol);
predicting template latents is the expensive step, so it runs once per distinct reference and
every query of that reference is matched against the same bank.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from nope_pl.retrieval.bank import TemplateBank, TemplateSet, UNetCallable, build_template_bank
from nope_pl.retrieval.matching import (
    MatchResult,
    Temperature,
    gather_results,
    match,
    ranked_fields,
    resolve_temperature,
    squared_l2_distances,
)

__all__ = [
    "MarginalMatchResult",
    "ReferenceBanks",
    "build_reference_banks",
    "estimate_poses",
    "match_pairs",
    "match_pairs_marginal",
]


@dataclass
class ReferenceBanks:
    """Template banks of the distinct references of a batch of pairs."""

    bank: TemplateBank  # (U, N, ...) one bank per distinct reference
    inverse: Tensor  # (B,) long: pair -> its reference's bank


@dataclass
class MarginalMatchResult(MatchResult):
    """A :class:`MatchResult` whose hypothesis about the reference was summed out
    (:func:`match_pairs_marginal`): ``topk_R`` / ``R_pred`` are each direction's rotation under
    its most probable hypothesis, which depends on the query."""

    R_directions: Tensor  # (B, N, 3, 3) each direction's rotation under its most probable hypothesis
    best_hypothesis: Tensor  # (B, N) long: that hypothesis
    hypothesis_prob: Tensor  # (B, H) posterior of each hypothesis, p(h | q) = sum_j p(h, j | q)


def build_reference_banks(
    unet: UNetCallable,
    ref_latent: Tensor,
    templates: TemplateSet,
    group_key: Tensor | None = None,
    chunk_size: int | None = 1024,
    dtype: torch.dtype | None = None,
) -> ReferenceBanks:
    """Predict the templates of each distinct reference once (see :func:`estimate_poses`)."""
    B = ref_latent.shape[0]
    if group_key is None:
        group_key = torch.arange(B, device=ref_latent.device)
    keys, inverse = torch.unique(group_key, return_inverse=True)  # (U,), (B,)
    first = torch.full((len(keys),), B, dtype=torch.long, device=inverse.device)
    first = first.scatter_reduce(0, inverse, torch.arange(B, device=inverse.device), "amin")
    R = templates.R_templates
    R_unique = R[first] if R.dim() == 4 else R
    bank = build_template_bank(
        unet, ref_latent[first], R_unique, templates.directions, chunk_size=chunk_size, dtype=dtype
    )
    return ReferenceBanks(bank, inverse)


def match_pairs(
    banks: ReferenceBanks, query_latent: Tensor, k: int = 5, temperature: Temperature = "auto",
    log_prior: Tensor | None = None,
) -> MatchResult:
    """Match each query (B, c, h, w) against the bank of its own reference; ``log_prior`` (B, N)
    weighs each query's templates by other evidence (see :func:`~nope_pl.retrieval.matching.match`)."""
    K = min(k, banks.bank.num_templates)
    parts = []
    for u in range(banks.bank.batch_size):
        idx = (banks.inverse == u).nonzero().squeeze(1)
        if len(idx):
            prior = None if log_prior is None else log_prior[idx.to(log_prior.device)]
            parts.append((idx, match(query_latent[idx], banks.bank.select(u), k=K,
                                     temperature=temperature, log_prior=prior)))
    return gather_results(parts, query_latent.shape[0])


def estimate_poses(
    unet: UNetCallable,
    ref_latent: Tensor,
    query_latent: Tensor,
    templates: TemplateSet,
    group_key: Tensor | None = None,
    k: int = 5,
    temperature: Temperature = "auto",
    chunk_size: int | None = 1024,
    dtype: torch.dtype | None = None,
) -> MatchResult:
    """Predict the templates of each distinct reference once, match every query against them.

    Args:
        unet: ``unet(ref_latent, R_query_ref)``, in eval mode.
        ref_latent: (B, c, h, w) reference latent of each pair.
        query_latent: (B, c, h, w) query latent of each pair.
        templates: ``R_templates`` (B, N, 3, 3) per pair or (N, 3, 3) shared; ``directions``
            (N, 3) shared by all pairs (the template grid).
        group_key: (B,) equal for pairs sharing a reference (default: each pair its own).
    """
    banks = build_reference_banks(unet, ref_latent, templates, group_key, chunk_size, dtype)
    return match_pairs(banks, query_latent, k, temperature)


def match_pairs_marginal(
    hypotheses: list[ReferenceBanks],
    log_weight: Tensor,
    query_latent: Tensor,
    k: int = 5,
    temperature: Temperature = "auto",
    log_prior: Tensor | None = None,
) -> MarginalMatchResult:
    """Match each query against the banks of several hypotheses about its reference (e.g. the
    reference camera's elevation), weighted by their prior, and marginalise the hypothesis out.

    The banks of all hypotheses share one template grid (the same N directions, each bank's
    rotations placed by its hypothesis). With ``d_hj`` the distance of the query to template
    ``j`` of hypothesis ``h`` and ``w_h`` the prior, the joint posterior is
    ``p(h, j | q) ∝ w_h exp(-d_hj / T)`` (one temperature for all hypotheses: the ``"auto"``
    rule on their pooled distances), so a hypothesis under which the query is explained better
    gains weight. The distribution over the grid is ``p(j | q) = sum_h p(h, j | q)``; top-k
    ranks the directions by it, each with the rotation of its most probable hypothesis.

    Args:
        hypotheses: H :class:`ReferenceBanks`, equal ``inverse`` and N.
        log_weight: (H,) or (B, H) log prior of each hypothesis.
        query_latent: (B, c, h, w).
        log_prior: (B, N) log prior of each template direction from other evidence, the same
            under every hypothesis (e.g. the query's estimated elevation: a direction's
            elevation does not depend on where the reference is assumed).
    """
    B, H = query_latent.shape[0], len(hypotheses)
    N = hypotheses[0].bank.num_templates
    if any(h.bank.num_templates != N for h in hypotheses):
        raise ValueError("every hypothesis needs the same number of templates")
    log_weight = log_weight.to(query_latent).expand(B, H) if log_weight.dim() == 1 else log_weight
    distances = query_latent.new_empty((B, H, N))
    R_all = query_latent.new_empty((B, H, N, 3, 3))
    for h, banks in enumerate(hypotheses):
        for u in range(banks.bank.batch_size):
            idx = (banks.inverse == u).nonzero().squeeze(1)
            if len(idx) == 0:
                continue
            bank = banks.bank.select(u)
            distances[idx, h] = squared_l2_distances(
                query_latent[idx].to(bank.latents.device), bank.latents, "mean", bank.sq_norms
            ).to(distances)
            R_all[idx, h] = bank.R_templates[0].to(R_all)
    pooled = distances.reshape(B, H * N)
    T = resolve_temperature(pooled, temperature)  # (B,)
    logits = -(pooled - pooled.amin(-1, keepdim=True)) / T[:, None]
    logits = logits.view(B, H, N) + log_weight[:, :, None]
    if log_prior is not None:
        logits = logits + log_prior.to(logits).expand(B, N)[:, None, :]
    joint = torch.log_softmax(logits.reshape(B, H * N), -1)
    joint = joint.view(B, H, N)
    log_prob = torch.logsumexp(joint, dim=1)  # (B, N) the hypothesis marginalised out
    K = min(k, N)
    topk_idx = log_prob.topk(K, dim=-1).indices
    best_h = joint.argmax(dim=1)  # (B, N) most probable hypothesis of each direction
    R_directions = R_all.gather(1, best_h[:, None, :, None, None].expand(B, 1, N, 3, 3)).squeeze(1)
    rows = torch.arange(B, device=topk_idx.device)[:, None]
    topk_R = R_directions[rows, topk_idx]  # (B, K, 3, 3)
    return MarginalMatchResult(
        distances=distances.gather(1, best_h[:, None]).squeeze(1),  # of each direction's best h
        temperature=T,
        **ranked_fields(log_prob, topk_idx, topk_R, hypotheses[0].bank.directions),
        R_directions=R_directions,
        best_hypothesis=best_h,
        hypothesis_prob=torch.logsumexp(joint, dim=2).exp(),
    )
