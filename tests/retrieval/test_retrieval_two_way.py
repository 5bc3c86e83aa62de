"""Two-way scoring (:mod:`nope_pl.retrieval.two_way`): a candidate ``R`` is also checked
backwards, the reference predicted from the query and ``R.T``; the two likelihoods multiply,
``log p2(j) = log p(j) - d_back(j) / T``, over the forward top-K (the rest get the largest
backward distance of the candidates)."""

from __future__ import annotations

import math

import pytest
import torch

from nope_pl.retrieval.bank import TemplateBank
from nope_pl.retrieval.matching import match
from nope_pl.retrieval.two_way import backward_distances, rerank_two_way

N, SHAPE = 12, (2, 3, 3)


def _rot(axis: int, deg: float) -> torch.Tensor:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    i, j = [a for a in range(3) if a != axis]
    R = torch.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _rotations(n: int) -> torch.Tensor:
    return torch.stack([_rot(0, 17 * j) @ _rot(1, 29 * j + 5) for j in range(n)])


class AsymmetricUNet(torch.nn.Module):
    """Depends on R's entries unevenly (R and R.T give different outputs)."""

    def forward(self, latent, R):
        w = R[:, 0, 1, None, None, None] - 2 * R[:, 1, 0, None, None, None] + R[:, 2, 2, None, None, None]
        return latent * w + R[:, 0, 2, None, None, None]


def _bank(B: int, seed: int = 0) -> TemplateBank:
    g = torch.Generator().manual_seed(seed)
    d = torch.randn(N, 3, generator=g)
    return TemplateBank(_rotations(N).expand(B, N, 3, 3), torch.randn(B, N, *SHAPE, generator=g),
                        d / d.norm(dim=-1, keepdim=True))


def test_backward_distances_by_hand():
    g = torch.Generator().manual_seed(1)
    ref, query = torch.randn(3, *SHAPE, generator=g), torch.randn(3, *SHAPE, generator=g)
    R = _rotations(12).view(3, 4, 3, 3)
    unet = AsymmetricUNet().eval()
    d = backward_distances(unet, ref, query, R, chunk_size=5)
    for b in range(3):
        for k in range(4):
            predicted = unet(query[b : b + 1], R[b, k].T[None])[0]  # the reference, from the query
            assert d[b, k] == pytest.approx(float(((predicted - ref[b]) ** 2).mean()), rel=1e-5)
    # one reference for every query: broadcast
    d1 = backward_distances(unet, ref[:1], query, R)
    assert d1[1, 2] == pytest.approx(float(((unet(query[1:2], R[1, 2].T[None])[0] - ref[0]) ** 2).mean()), rel=1e-5)
    with pytest.raises(ValueError, match="R_candidates"):
        backward_distances(unet, ref, query, R[:2])


def test_rerank_multiplies_the_two_likelihoods():
    """Without a prior, the re-ranked order is that of the summed distances over the candidates;
    the distribution is ``softmax(log p - d_back_filled / T)``, the filled value the largest
    candidate's; the non-candidates' probabilities are never raised against the best candidate."""
    B, K = 2, 5
    g = torch.Generator().manual_seed(2)
    bank = _bank(B)
    query = torch.randn(B, *SHAPE, generator=g)
    fwd = match(query, bank, k=K, temperature=0.3)
    d_back = torch.rand(B, K, generator=g)
    out = rerank_two_way(fwd, d_back, bank.directions, k=3)
    assert out.topk_idx.shape == (B, 3) and out.topk_R.shape == (B, 3, 3, 3)
    for b in range(B):
        d_fwd = fwd.distances[b, fwd.topk_idx[b]]
        best = fwd.topk_idx[b][(d_fwd + d_back[b]).argsort()[:3]]
        assert out.topk_idx[b].tolist() == best.tolist()
        assert torch.equal(out.topk_R[b], bank.R_templates[b, best])
        assert torch.equal(out.R_pred[b], bank.R_templates[b, best[0]])
        filled = torch.full((N,), float(d_back[b].max()))
        filled[fwd.topk_idx[b]] = d_back[b]
        expected = torch.softmax(fwd.log_prob[b] - filled / 0.3, dim=-1)
        torch.testing.assert_close(out.prob[b], expected, rtol=1e-5, atol=1e-7)
        torch.testing.assert_close(out.topk_scores[b], expected[best], rtol=1e-5, atol=1e-7)
        others = torch.ones(N, dtype=torch.bool)
        others[fwd.topk_idx[b]] = False
        top = out.topk_idx[b, 0]
        ratio_after = out.prob[b, others] / out.prob[b, top]
        ratio_before = fwd.prob[b, others] / fwd.prob[b, top]
        assert (ratio_after <= ratio_before * (1 + 1e-5)).all()
    assert torch.equal(out.distances, fwd.distances)  # the forward distances are kept
    assert out.ambiguity.entropy.shape == (B,)


def test_an_equal_backward_distance_changes_nothing():
    bank = _bank(2, seed=3)
    query = torch.randn(2, *SHAPE, generator=torch.Generator().manual_seed(4))
    fwd = match(query, bank, k=4, temperature="auto")
    out = rerank_two_way(fwd, torch.full((2, 4), 0.7), bank.directions)
    assert torch.equal(out.topk_idx, fwd.topk_idx)
    torch.testing.assert_close(out.prob, fwd.prob)


def test_rerank_checks_its_inputs():
    bank = _bank(1)
    fwd = match(torch.zeros(1, *SHAPE), bank, k=4)
    with pytest.raises(ValueError, match="d_back"):
        rerank_two_way(fwd, torch.zeros(1, 3), bank.directions)


# ------------------------------------------------------------------ the mirrored pair
def _project(R: torch.Tensor, points: torch.Tensor, t: float = 3.0) -> torch.Tensor:
    """Pixel x, y (focal 1, principal point 0) of object points seen by a camera with rotation
    ``R`` (object -> camera, OpenCV) at distance ``t``."""
    cam = points @ R.T + torch.tensor([0.0, 0.0, t])
    return cam[:, :2] / cam[:, 2:]


def test_a_left_right_flip_is_the_mirrored_object_under_M_R_M():
    """The convention behind ``mirror_pair``, checked by projection: the image of an object
    flipped left-right (pixel x -> -x) is the image of the mirrored object ``M X`` seen with
    ``M R M``; so a pair whose two images are flipped has the relative rotation ``M R_query_ref
    M`` (:func:`mirrored_rotations`), with ``R_query_ref = R_query R_ref.T``."""
    from nope_pl.geometry import relative_rotation
    from nope_pl.retrieval.two_way import MIRROR, mirrored_rotations

    g = torch.Generator().manual_seed(7)
    points = torch.randn(20, 3, generator=g) * 0.5
    R_ref, R_query = _rot(0, 30) @ _rot(2, 50), _rot(1, -40) @ _rot(0, 110)
    for R in (R_ref, R_query):
        flipped = _project(R, points) * torch.tensor([-1.0, 1.0])
        torch.testing.assert_close(_project(MIRROR @ R @ MIRROR, points @ MIRROR.T), flipped)
    mirrored = relative_rotation(MIRROR @ R_query @ MIRROR, MIRROR @ R_ref @ MIRROR)
    torch.testing.assert_close(mirrored_rotations(relative_rotation(R_query, R_ref)), mirrored)
    assert torch.det(mirrored) == pytest.approx(1.0)  # a rotation, not a reflection


def test_mirrored_distances_by_hand():
    """Forward and backward on the flipped latents at ``M R M``: ``||F(z_ref', M R M) -
    z_query'||^2`` and ``||F(z_query', M R.T M) - z_ref'||^2`` (:func:`mirrored_directions`),
    their sum :func:`mirrored_distances`; one flipped reference broadcasts."""
    from nope_pl.retrieval.two_way import MIRROR, mirrored_directions, mirrored_distances

    g = torch.Generator().manual_seed(8)
    ref_m, query_m = torch.randn(3, *SHAPE, generator=g), torch.randn(3, *SHAPE, generator=g)
    R = _rotations(12).view(3, 4, 3, 3)
    unet = AsymmetricUNet().eval()

    def by_hand(ref, b, k):
        R_m = MIRROR @ R[b, k] @ MIRROR
        forward = ((unet(ref[None], R_m[None])[0] - query_m[b]) ** 2).mean()
        backward = ((unet(query_m[b : b + 1], R_m.T[None])[0] - ref) ** 2).mean()
        return float(forward), float(backward)

    d = mirrored_distances(unet, ref_m, query_m, R, chunk_size=5)
    forward, backward = mirrored_directions(unet, ref_m, query_m, R, chunk_size=5)
    for b in range(3):
        for k in range(4):
            f, r = by_hand(ref_m[b], b, k)
            assert forward[b, k] == pytest.approx(f, rel=1e-5)
            assert backward[b, k] == pytest.approx(r, rel=1e-5)
            assert d[b, k] == pytest.approx(f + r, rel=1e-5)
    d1 = mirrored_distances(unet, ref_m[:1], query_m, R)
    assert d1[2, 1] == pytest.approx(sum(by_hand(ref_m[0], 2, 1)), rel=1e-5)


def test_rescore_with_the_mirrored_pair_ranks_by_the_four_distances():
    """``rescore_two_way(mirror=...)``: the candidates re-ranked by forward + backward + the
    mirrored pair's two distances; without ``mirror``, by the first two."""
    from nope_pl.retrieval.two_way import mirrored_distances, rescore_two_way

    B, K = 2, 6
    g = torch.Generator().manual_seed(9)
    bank = _bank(B, seed=5)
    unet = AsymmetricUNet().eval()
    ref, query = torch.randn(B, *SHAPE, generator=g), torch.randn(B, *SHAPE, generator=g)
    ref_m, query_m = torch.randn(B, *SHAPE, generator=g), torch.randn(B, *SHAPE, generator=g)
    fwd = match(query, bank, k=K, temperature=0.5)
    two = rescore_two_way(unet, ref, query, fwd, bank.directions)
    four = rescore_two_way(unet, ref, query, fwd, bank.directions, mirror=(ref_m, query_m))
    d_fwd = fwd.distances.gather(1, fwd.topk_idx)
    d_back = backward_distances(unet, ref, query, fwd.topk_R)
    d_mirror = mirrored_distances(unet, ref_m, query_m, fwd.topk_R)
    for out, total in ((two, d_fwd + d_back), (four, d_fwd + d_back + d_mirror)):
        expected = fwd.topk_idx.gather(1, total.argsort(1))
        assert torch.equal(out.topk_idx, expected)
    assert not torch.equal(two.topk_idx, four.topk_idx)  # the mirrored readings count here


def test_the_mirrored_pair_averages_each_direction_so_a_prior_weighs_as_with_two_way():
    """With a prior (the query's elevation), the candidates' log probabilities are
    ``-(d_fwd + d_back + d_fwd' + d_back') / (2 T) + prior`` (renormalised): each direction's
    distance the mean of the pair's and its mirror's, the two-way score's scale."""
    from nope_pl.retrieval.two_way import mirrored_distances, rescore_two_way

    B, K, T = 2, 5, 0.4
    g = torch.Generator().manual_seed(11)
    bank = _bank(B, seed=6)
    unet = AsymmetricUNet().eval()
    ref, query, ref_m, query_m = (torch.randn(B, *SHAPE, generator=g) for _ in range(4))
    prior = torch.randn(B, N, generator=g)
    fwd = match(query, bank, k=K, temperature=T, log_prior=prior)
    out = rescore_two_way(unet, ref, query, fwd, bank.directions, mirror=(ref_m, query_m))
    d_fwd = fwd.distances.gather(1, fwd.topk_idx)
    total = (d_fwd + backward_distances(unet, ref, query, fwd.topk_R)
             + mirrored_distances(unet, ref_m, query_m, fwd.topk_R))
    score = -total / (2 * T) + prior.gather(1, fwd.topk_idx)
    for b in range(B):
        got = out.log_prob[b, fwd.topk_idx[b]]
        torch.testing.assert_close(got - got.max(), score[b] - score[b].max(), rtol=1e-4, atol=1e-5)
