"""Two-way scoring: each candidate template checked forward and backward.

The U-Net ``F`` predicts the QUERY's latent from the reference's and a relative rotation ``R``
(the template bank, the forward direction). It was trained on pairs in both orders, so it also
predicts the REFERENCE's latent from the query's and ``R.T`` (the backward direction). A right
template explains both; a wrong one (a front/back flip that happens to look like the query from
the reference) need not look like the reference from the query.

:func:`rerank_two_way` takes a forward match (top-``K`` candidates) and adds, for each
candidate ``j``, its backward distance ``d_back(j) = ||F(z_query, R_j.T) - z_ref||^2`` (the
mean over the latent's elements, as the forward distances) at the forward temperature ``T``:

    log p2(j) = log p(j) - d_back(j) / T  (renormalised)

i.e. the two likelihoods multiplied, the forward one with its prior if it had one. Only the
``K`` candidates are checked backwards (``K`` U-Net passes per query, against 337 per reference
for the forward bank); every other template is given the largest backward distance of the
candidates, so its (already small) probability is never raised. Top-k, the distribution and
its ambiguity summary are those of ``p2``; ``distances`` stay the forward ones.
Measured in docs/results.md ("A template scored in both directions"). :data:`DEFAULT_TWO_WAY`
is the project's default for ``test`` and ``pose`` since 2026-12-20, adopted by the held-out
cross-validation over categories (rule fixed in advance; the unseen categories not consulted).

The mirrored pair (:func:`mirrored_distances`, ``mirror_pair``; :data:`DEFAULT_MIRROR_PAIR`
since 2026-12-21, adopted the same way): both images flipped left-right show the mirror image
of the object, whose relative rotation is ``M R M`` (:data:`MIRROR`); the candidates are read
forward and backward on that pair too, each direction's distance the mean of the pair's and
its mirror's (:func:`rescore_two_way`).
"""

from __future__ import annotations

import dataclasses

import torch
from torch import Tensor

from nope_pl.retrieval.ambiguity import AmbiguityConfig
from nope_pl.retrieval.bank import DEFAULT_CHUNK_SIZE, UNetCallable, build_template_bank
from nope_pl.retrieval.matching import MatchResult, ranked_fields, squared_l2_distances

__all__ = [
    "DEFAULT_MIRROR_PAIR",
    "DEFAULT_TWO_WAY",
    "MIRROR",
    "backward_distances",
    "check_two_way",
    "mirrored_directions",
    "mirrored_distances",
    "mirrored_rotations",
    "rerank_two_way",
    "rescore_two_way",
]

#: the forward top-K re-scored backwards by ``test`` (NopeModule) and ``pose`` unless told
#: otherwise: K=40 raised Acc30 on 3 of 4 held-out folds in both the benchmark (+2.25 points)
#: and the elevation-hint (+2.22) readings, for 40 more U-Net passes per query against 337 for
#: a reference's bank (docs/results.md, "A template scored in both directions")
DEFAULT_TWO_WAY = 40
#: the two-way candidates also read on the pair flipped left-right (:func:`mirrored_distances`)
#: by ``test`` and ``pose`` unless told otherwise (docs/results.md, "The mirrored pair as a
#: third and fourth reading")
DEFAULT_MIRROR_PAIR = True


def check_two_way(value: int, option: str = "two_way") -> int:
    """``value`` (the candidates re-scored; 0 off) if it is >= 0, else a ValueError naming ``option``."""
    if value < 0:
        raise ValueError(f"{option} {value}: the number of candidates re-scored, >= 0 (0: off)")
    return int(value)


def backward_distances(
    unet: UNetCallable,
    ref_latent: Tensor,
    query_latent: Tensor,
    R_candidates: Tensor,
    chunk_size: int | None = DEFAULT_CHUNK_SIZE,
    dtype: torch.dtype | None = None,
) -> Tensor:
    """(B, K) ``||F(z_query, R.T) - z_ref||^2`` (mean over elements) of each pair's candidate
    ``R_query_ref`` ``R_candidates`` (B, K, 3, 3); ``ref_latent`` / ``query_latent`` (B, c, h, w)
    or a single reference (1, c, h, w) for all queries. ``dtype`` as for the bank."""
    B = query_latent.shape[0]
    if R_candidates.dim() != 4 or R_candidates.shape[0] != B:
        raise ValueError(f"R_candidates must be (B={B}, K, 3, 3), got {tuple(R_candidates.shape)}")
    ref_latent = ref_latent.to(query_latent.device).expand(B, *ref_latent.shape[1:])
    predicted = build_template_bank(
        unet, query_latent, R_candidates.transpose(-1, -2), chunk_size=chunk_size, dtype=dtype
    ).latents  # (B, K, c, h, w): the reference seen from each candidate, predicted from the query
    return squared_l2_distances(ref_latent.float(), predicted)


#: a left-right flip of the image: x -> -x in the (OpenCV) camera frame
MIRROR = torch.diag(torch.tensor([-1.0, 1.0, 1.0]))


def mirrored_rotations(R: Tensor) -> Tensor:
    """``M R M`` (``M`` = :data:`MIRROR`): the relative rotation ``R_query_ref`` of a pair whose
    two images are flipped left-right (the mirror image of the object, seen by mirrored
    cameras; ``R_query_ref`` is in camera frames)."""
    M = MIRROR.to(R)
    return M @ R @ M


def mirrored_directions(
    unet: UNetCallable,
    ref_latent_mirror: Tensor,
    query_latent_mirror: Tensor,
    R_candidates: Tensor,
    chunk_size: int | None = DEFAULT_CHUNK_SIZE,
    dtype: torch.dtype | None = None,
) -> tuple[Tensor, Tensor]:
    """The forward and the backward distance, (B, K) each, of each candidate ``R_query_ref``
    ``R_candidates`` (B, K, 3, 3) on the pair flipped left-right (latents of the flipped
    images, (B or 1, c, h, w) as in :func:`backward_distances`): ``||F(z_ref', M R M) -
    z_query'||^2`` and ``||F(z_query', M R.T M) - z_ref'||^2``."""
    R_m = mirrored_rotations(R_candidates)
    B = query_latent_mirror.shape[0]
    ref_m = ref_latent_mirror.to(query_latent_mirror.device).expand(B, *ref_latent_mirror.shape[1:])
    # backward_distances(u, A, Q, R) = ||F(Q, R.T) - A||^2: with A, Q swapped, the forward one
    forward = backward_distances(unet, query_latent_mirror, ref_m, R_m.transpose(-1, -2), chunk_size, dtype)
    return forward, backward_distances(unet, ref_m, query_latent_mirror, R_m, chunk_size, dtype)


def mirrored_distances(
    unet: UNetCallable,
    ref_latent_mirror: Tensor,
    query_latent_mirror: Tensor,
    R_candidates: Tensor,
    chunk_size: int | None = DEFAULT_CHUNK_SIZE,
    dtype: torch.dtype | None = None,
) -> Tensor:
    """(B, K) the forward plus the backward distance of :func:`mirrored_directions`: what the
    mirrored pair adds to each candidate's two-way score."""
    forward, backward = mirrored_directions(
        unet, ref_latent_mirror, query_latent_mirror, R_candidates, chunk_size, dtype
    )
    return forward + backward


def rerank_two_way(
    result: MatchResult,
    d_back: Tensor,
    directions: Tensor,
    k: int | None = None,
    ambiguity: AmbiguityConfig | None = None,
) -> MatchResult:
    """``result`` re-scored by the backward distances ``d_back`` (B, K) of its top-K candidates
    (:func:`backward_distances` of ``result.topk_R``); ``directions`` (N, 3) or (B, N, 3) the
    templates' camera directions (for the ambiguity summary); ``k`` candidates kept (default
    all K). Works for a marginal match as well (its fields beyond :class:`MatchResult` kept)."""
    B, K = result.topk_idx.shape
    if d_back.shape != (B, K):
        raise ValueError(f"d_back must be (B={B}, K={K}), got {tuple(d_back.shape)}")
    d_back = d_back.to(result.log_prob)
    filled = d_back.amax(1, keepdim=True).expand_as(result.log_prob).clone()
    filled.scatter_(1, result.topk_idx, d_back)
    log_prob = torch.log_softmax(result.log_prob - filled / result.temperature.to(filled)[:, None], dim=-1)
    order = log_prob.gather(1, result.topk_idx).argsort(dim=1, descending=True, stable=True)[:, : k or K]
    topk_idx = result.topk_idx.gather(1, order)
    topk_R = result.topk_R.gather(1, order[..., None, None].expand(*order.shape, 3, 3))
    return dataclasses.replace(result, **ranked_fields(log_prob, topk_idx, topk_R, directions, ambiguity))


def rescore_two_way(
    unet: UNetCallable,
    ref_latent: Tensor,
    query_latent: Tensor,
    result: MatchResult,
    directions: Tensor,
    k: int | None = None,
    chunk_size: int | None = DEFAULT_CHUNK_SIZE,
    dtype: torch.dtype | None = None,
    mirror: tuple[Tensor, Tensor] | None = None,
) -> MatchResult:
    """:func:`backward_distances` of ``result``'s candidates, then :func:`rerank_two_way`: what
    ``NopeModule(two_way=K)`` and ``NopePoseEstimator(two_way=K)`` run after the forward match.
    ``mirror`` (the reference's and the query's latents of the images flipped left-right) reads
    each candidate on the flipped pair too (``mirror_pair``): each direction's distance becomes
    the mean of the pair's and its mirror's, so a candidate is scored by
    ``(d_fwd + d_back + d_fwd' + d_back') / 2 / T`` -- the order of the four distances' sum, on
    the scale of the two-way score, so that a prior (the query's elevation) and the
    distribution's sharpness weigh as they do with two-way alone. Put in
    :func:`rerank_two_way`'s terms: ``d_back`` is replaced by ``(d_back + d_fwd' + d_back' -
    d_fwd) / 2``."""
    d_back = backward_distances(unet, ref_latent, query_latent, result.topk_R, chunk_size, dtype)
    if mirror is not None:
        d_mirror = mirrored_distances(unet, *mirror, result.topk_R, chunk_size, dtype)
        d_fwd = result.distances.gather(1, result.topk_idx).to(d_back)
        d_back = (d_back + d_mirror - d_fwd) / 2
    return rerank_two_way(result, d_back, directions, k)
