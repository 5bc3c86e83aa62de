"""Ambiguity of a pose distribution over template viewpoints: entropy and distinct modes.

A symmetric object (or a view that hides the distinguishing detail) gives several templates
that match the query equally well; NOPE's distribution then has several separated peaks on the
viewpoint sphere. The mode rule, with the defaults of :class:`AmbiguityConfig`:

1. Neighbourhood graph: two template directions are neighbours when the angle between them is
   below ``neighbour_factor`` (1.5) times the median nearest-neighbour spacing of the grid. On
   icosphere grids this is exactly the 1-ring (5-6 neighbours, fewer on the hemisphere edge):
   the longest 1-ring edge is at most 1.15 x and the closest 2-ring vertex at least 1.6 x the
   median spacing at every level.
2. Local maxima: templates whose probability is higher than each neighbour's (ties broken by
   the lower index, so a plateau is not counted once per template).
3. Mode mass: probability of the peak plus its neighbours (robust to a true peak falling
   between grid points). Peaks with mass below ``min_relative_mass`` (0.25) times the largest
   peak mass are discarded.
4. Separation: greedily, strongest first, a peak within ``min_separation_deg`` (30, the Acc30
   tolerance: closer modes are not different answers for the metric) of a kept one is dropped.

``is_ambiguous`` is ``num_modes >= 2``, or, when ``max_normalized_entropy`` is set, also an
entropy above that fraction of ``log N``.

:func:`distinct_candidates` is the same separation applied to a ranked candidate list (whatever
the mass): k hypotheses at least 30 degrees apart in rotation, rather than the k best templates,
which are often neighbours of one another.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

__all__ = [
    "AmbiguityConfig",
    "AmbiguitySummary",
    "DISTINCT_POOL",
    "ViewpointGraph",
    "distinct_candidates",
    "distinct_confidence",
    "find_modes",
    "summarize_ambiguity",
    "viewpoint_graph",
]


#: the most probable templates among which ``pose`` picks its k distinct hypotheses
#: (:func:`distinct_candidates`): as many as the two-way ranking re-scores by default
DISTINCT_POOL = 40


@dataclass(frozen=True)
class AmbiguityConfig:
    """Parameters of the mode rule (see the module docstring)."""

    neighbour_factor: float = 1.5  # neighbours: angle < factor x median nearest-neighbour spacing
    min_relative_mass: float = 0.25  # a peak counts if its mass >= this x the strongest peak's
    min_separation_deg: float = 30.0  # peaks closer than this (degrees) are one mode
    max_normalized_entropy: float | None = None  # also ambiguous if entropy / log N exceeds this


@dataclass
class ViewpointGraph:
    """Neighbour lists of template directions, padded to the largest degree K."""

    directions: Tensor  # (G, N, 3) unit; G is 1 (shared grid) or B
    neighbours: Tensor  # (G, N, K) long, padded with the node's own index
    valid: Tensor  # (G, N, K) bool, False on padding
    spacing_deg: Tensor  # (G,) median nearest-neighbour angle


@dataclass
class AmbiguitySummary:
    """Per-item ambiguity of a pose distribution over N templates."""

    entropy: Tensor  # (B,) nats
    normalized_entropy: Tensor  # (B,) entropy / log N, in [0, 1]
    num_modes: Tensor  # (B,) long, >= 1
    mode_indices: Tensor  # (B, M) long template indices, strongest first, padded with -1
    mode_mass: Tensor  # (B, M) mass of each mode's peak + neighbours, padded with 0
    is_ambiguous: Tensor  # (B,) bool


def viewpoint_graph(directions: Tensor, neighbour_factor: float = 1.5) -> ViewpointGraph:
    """Neighbourhood graph of template directions (N, 3) or (G, N, 3)."""
    d = torch.nn.functional.normalize(directions.float(), dim=-1)
    if d.dim() == 2:
        d = d.unsqueeze(0)
    N = d.shape[1]
    cos = (d @ d.transpose(-1, -2)).clamp(-1.0, 1.0)  # (G, N, N)
    cos.diagonal(dim1=-2, dim2=-1).fill_(-2.0)  # a direction is not its own neighbour
    spacing = torch.rad2deg(torch.acos(cos.amax(-1).clamp(-1.0, 1.0))).median(-1).values  # (G,)
    threshold = torch.cos(torch.deg2rad(neighbour_factor * spacing)).clamp(-1.0, 1.0)
    adjacent = cos > threshold[:, None, None]  # (G, N, N): angle < factor x spacing
    K = max(int(adjacent.sum(-1).max()), 1)
    order = adjacent.to(torch.uint8).topk(K, dim=-1).indices  # neighbours first, then padding
    valid = adjacent.gather(-1, order)
    own = torch.arange(N, device=d.device).view(1, N, 1).expand_as(order)
    return ViewpointGraph(d, torch.where(valid, order, own), valid, spacing)


def _greedy_separation(close: Tensor, valid: Tensor, limit: int | None = None) -> Tensor:
    """(B, M) bool: strongest first, each valid item kept unless ``close`` (B, M, M) to one kept
    before it, until ``limit`` are kept; vectorised over the batch (M is small)."""
    keep = torch.zeros_like(valid)
    for r in range(valid.shape[1]):
        allowed = valid[:, r] & ~(keep[:, :r] & close[:, r, :r]).any(-1)
        keep[:, r] = allowed if limit is None else allowed & (keep.sum(1) < limit)
    return keep


def find_modes(
    prob: Tensor, graph: ViewpointGraph, config: AmbiguityConfig | None = None
) -> tuple[Tensor, Tensor, Tensor]:
    """Distinct modes of ``prob`` (B, N) on the viewpoint graph.

    Returns:
        ``mode_indices`` (B, M) long padded with -1, ``mode_mass`` (B, M) padded with 0, both
        strongest first, and ``num_modes`` (B,) long.
    """
    config = config or AmbiguityConfig()
    B, N = prob.shape
    G = graph.neighbours.shape[0]
    nbr = graph.neighbours.expand(B, -1, -1) if G == 1 else graph.neighbours  # (B, N, K)
    valid = graph.valid.expand(B, -1, -1) if G == 1 else graph.valid
    p_nbr = prob.gather(1, nbr.reshape(B, -1)).view_as(nbr)  # (B, N, K)
    p_own = prob.unsqueeze(-1)
    idx_own = torch.arange(N, device=prob.device).view(1, N, 1)
    beats = (p_own > p_nbr) | ((p_own == p_nbr) & (idx_own < nbr))
    is_peak = (beats | ~valid).all(-1)  # (B, N)
    mass = prob + (p_nbr * valid).sum(-1)  # (B, N)

    peak_mass = torch.where(is_peak, mass, torch.zeros_like(mass))
    strongest = peak_mass.amax(-1, keepdim=True)
    candidate = is_peak & (peak_mass >= config.min_relative_mass * strongest)
    M = int(candidate.sum(-1).max())
    order = torch.where(candidate, peak_mass, torch.full_like(mass, -1.0)).argsort(
        dim=-1, descending=True, stable=True
    )[:, :M]  # (B, M)
    cand_valid = candidate.gather(1, order)
    dirs = graph.directions.expand(B, -1, -1) if G == 1 else graph.directions
    cand_dirs = dirs.gather(1, order.unsqueeze(-1).expand(-1, -1, 3))  # (B, M, 3)
    close = cand_dirs @ cand_dirs.transpose(-1, -2) > math.cos(
        math.radians(config.min_separation_deg)
    )  # (B, M, M)
    keep = _greedy_separation(close, cand_valid)

    num_modes = keep.sum(-1)
    # Compact the kept modes to the front, preserving strength order.
    rank = keep.to(torch.int8).argsort(dim=-1, descending=True, stable=True)
    M_out = max(int(num_modes.max()), 1)
    rank = rank[:, :M_out]
    kept = keep.gather(1, rank)
    mode_indices = torch.where(kept, order.gather(1, rank), -1)
    mode_mass = torch.where(mode_indices >= 0, mass.gather(1, mode_indices.clamp_min(0)), 0.0)
    return mode_indices, mode_mass, num_modes


def summarize_ambiguity(
    prob: Tensor,
    directions: Tensor | ViewpointGraph,
    config: AmbiguityConfig | None = None,
    log_prob: Tensor | None = None,
) -> AmbiguitySummary:
    """Entropy and modes of a pose distribution over template viewpoints.

    Args:
        prob: (B, N) probabilities summing to one over N.
        directions: (N, 3) or (B, N, 3) template camera directions, or a prebuilt graph.
        config: the mode rule (default :class:`AmbiguityConfig()`).
        log_prob: (B, N) log of ``prob`` if already known (more accurate entropy).
    """
    if prob.dim() != 2:
        raise ValueError(f"prob must be (B, N), got {tuple(prob.shape)}")
    config = config or AmbiguityConfig()
    prob = prob.float()
    N = prob.shape[1]
    graph = (
        directions
        if isinstance(directions, ViewpointGraph)
        else viewpoint_graph(directions.to(prob.device), config.neighbour_factor)
    )
    if graph.directions.shape[1] != N:
        raise ValueError(f"{graph.directions.shape[1]} directions for {N} probabilities")
    if log_prob is None:
        entropy = -torch.special.xlogy(prob, prob).sum(-1)
    else:
        entropy = -(prob * log_prob.float()).sum(-1)
    normalized = entropy / math.log(N) if N > 1 else torch.zeros_like(entropy)
    mode_indices, mode_mass, num_modes = find_modes(prob, graph, config)
    is_ambiguous = num_modes >= 2
    if config.max_normalized_entropy is not None:
        is_ambiguous = is_ambiguous | (normalized > config.max_normalized_entropy)
    return AmbiguitySummary(entropy, normalized, num_modes, mode_indices, mode_mass, is_ambiguous)


def distinct_candidates(
    R_ranked: Tensor, k: int, min_separation_deg: float = AmbiguityConfig.min_separation_deg
) -> Tensor:
    """(B, k) positions in the ranked candidate rotations ``R_ranked`` (B, M, 3, 3), best first,
    of k distinct hypotheses: greedily, each candidate at least ``min_separation_deg`` (geodesic,
    no symmetry: it is unknown at inference) from every better-ranked one kept. Where fewer than
    ``k`` are that far apart, the best remaining candidates fill the list, in rank order, so it
    always has ``k`` (``k <= M``); the first is always the top-1."""
    if R_ranked.dim() != 4 or R_ranked.shape[-2:] != (3, 3):
        raise ValueError(f"R_ranked must be (B, M, 3, 3), got {tuple(R_ranked.shape)}")
    B, M = R_ranked.shape[:2]
    if not 1 <= k <= M:
        raise ValueError(f"k must be in [1, {M}] (the candidates), got {k}")
    R = R_ranked.float()
    cos = ((torch.einsum("bmij,bnij->bmn", R, R) - 1) / 2).clamp(-1.0, 1.0)
    close = cos > math.cos(math.radians(min_separation_deg))  # (B, M, M)
    keep = _greedy_separation(close, torch.ones(B, M, dtype=torch.bool, device=R.device), limit=k)
    rank = torch.arange(M, device=R.device).expand(B, M)
    return torch.where(keep, rank, rank + M).argsort(1)[:, :k]  # kept first, then the rest


def distinct_confidence(log_prob: Tensor, distinct_idx: Tensor, temperature: Tensor | float) -> Tensor:
    """(B,) how far to trust each top-1, higher is better: ``T * (log p(top-1) - log p(best
    distinct alternative))``, i.e. the gap in the ranking's latent distance between the top-1
    and the best answer at least 30 degrees from it. ``log_prob`` (B, N) over the templates,
    ``distinct_idx`` (B, >= 2) template indices of the distinct hypotheses (the top-1 first, as
    :func:`distinct_candidates` orders them), ``temperature`` (B,) or a scalar. Not a
    probability: pose.json's ``confidence``, chosen among six statistics on training
    categories' new objects (docs/results.md, "What the distribution tells")."""
    if distinct_idx.dim() != 2 or distinct_idx.shape[1] < 2:
        raise ValueError(f"distinct_idx must be (B, >=2), got {tuple(distinct_idx.shape)}")
    pair = log_prob.gather(1, distinct_idx[:, :2].to(log_prob.device))
    return (pair[:, 0] - pair[:, 1]) * torch.as_tensor(temperature, dtype=pair.dtype, device=pair.device)
