"""Several hypotheses about the reference (three elevations) scored jointly, the hypothesis
marginalised out: ``p(j | q) = sum_h w_h exp(-d_hj / T) / Z`` over one shared template grid."""

from __future__ import annotations

import math

import pytest
import torch

from nope_pl.models.elevation import ElevationEstimate
from nope_pl.retrieval.bank import TemplateBank
from nope_pl.retrieval.estimate import ReferenceBanks, match_pairs, match_pairs_marginal

N, SHAPE = 6, (1, 2, 2)


def _grid() -> torch.Tensor:
    d = torch.randn(N, 3, generator=torch.Generator().manual_seed(0))
    return d / d.norm(dim=-1, keepdim=True)


def _banks(latents: torch.Tensor, R: torch.Tensor) -> ReferenceBanks:
    """One reference, (N, *SHAPE) latents and (N, 3, 3) rotations."""
    return ReferenceBanks(TemplateBank(R[None], latents[None], _grid()), torch.zeros(2, dtype=torch.long))


def _rotz(deg: float) -> torch.Tensor:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_joint_posterior_by_hand():
    gen = torch.Generator().manual_seed(1)
    lat = [torch.randn(N, *SHAPE, generator=gen) for _ in range(2)]
    R = [torch.stack([_rotz(10 * j + 100 * h) for j in range(N)]) for h in range(2)]
    query = torch.randn(2, *SHAPE, generator=gen)
    log_w = torch.tensor([0.75, 0.25]).log()
    out = match_pairs_marginal([_banks(lat[0], R[0]), _banks(lat[1], R[1])], log_w, query, k=3,
                               temperature=0.5)
    for b in range(2):
        d = torch.stack([((query[b] - lat[h]) ** 2).flatten(1).mean(-1) for h in range(2)])  # (2, N)
        joint = torch.tensor([0.75, 0.25])[:, None] * torch.exp(-d / 0.5)
        joint = joint / joint.sum()
        marginal = joint.sum(0)
        torch.testing.assert_close(out.prob[b], marginal, rtol=1e-5, atol=1e-6)
        order = marginal.argsort(descending=True)[:3]
        assert out.pred_idx[b] == order[0]
        for rank, j in enumerate(order):
            h = int(joint[:, j].argmax())
            torch.testing.assert_close(out.topk_R[b, rank], R[h][j])  # its likelier hypothesis


def test_one_hypothesis_is_the_plain_matcher():
    gen = torch.Generator().manual_seed(2)
    lat = torch.randn(N, *SHAPE, generator=gen)
    R = torch.stack([_rotz(30 * j) for j in range(N)])
    query = torch.randn(2, *SHAPE, generator=gen)
    one = match_pairs_marginal([_banks(lat, R)], torch.zeros(1), query, k=4)
    plain = match_pairs(_banks(lat, R), query, k=4)
    torch.testing.assert_close(one.prob, plain.prob)
    torch.testing.assert_close(one.topk_R, plain.topk_R)
    torch.testing.assert_close(one.ambiguity.entropy, plain.ambiguity.entropy)
    torch.testing.assert_close(one.distances, plain.distances)


def test_the_hypothesis_that_explains_the_query_wins_over_its_prior():
    """The query equals template 2 of the less likely hypothesis: with a sharp temperature the
    evidence overrides a 4:1 prior."""
    gen = torch.Generator().manual_seed(3)
    lat = [torch.randn(N, *SHAPE, generator=gen) for _ in range(2)]
    R = [torch.stack([_rotz(10 * j + 100 * h) for j in range(N)]) for h in range(2)]
    query = lat[1][2][None].expand(2, *SHAPE)
    out = match_pairs_marginal([_banks(lat[0], R[0]), _banks(lat[1], R[1])],
                               torch.tensor([0.8, 0.2]).log(), query, k=1, temperature=0.01)
    assert out.pred_idx.tolist() == [2, 2]
    torch.testing.assert_close(out.topk_R[:, 0], R[1][2].expand(2, 3, 3))


def test_elevation_hypotheses_are_the_three_point_gauss_hermite_rule():
    est = ElevationEstimate(elevation_deg=torch.tensor([30.0, 85.0]), std_deg=torch.tensor([5.0, 10.0]),
                            prob=torch.zeros(2, 18))
    elevations, log_w = est.hypotheses()
    s3 = 3 ** 0.5
    torch.testing.assert_close(elevations[0], torch.tensor([30.0, 30 - 5 * s3, 30 + 5 * s3]))
    torch.testing.assert_close(elevations[1], torch.tensor([85.0, 85 - 10 * s3, 90.0]))  # clamped
    w = log_w.exp()
    torch.testing.assert_close(w, torch.tensor([2 / 3, 1 / 6, 1 / 6]))
    # the rule integrates x^2 and x^4 of a standard normal exactly (1 and 3)
    x = torch.tensor([0.0, -s3, s3])
    assert float((w * x**2).sum()) == pytest.approx(1.0)
    assert float((w * x**4).sum()) == pytest.approx(3.0)


def test_pairs_sharing_references_get_the_result_of_their_own_bank(fake_unet, ref_latents):
    """match_pairs: each query against its reference's bank, built once per distinct
    reference; the gathered MatchResult equals matching each pair alone (modes padded)."""
    from nope_pl.retrieval.bank import benchmark_templates
    from nope_pl.retrieval.estimate import build_reference_banks
    from nope_pl.retrieval.matching import match

    unet, refs = fake_unet(), ref_latents(2)
    R_ref = torch.stack([_rotz(0), _rotz(40)])
    pair_ref = torch.tensor([1, 0, 1])  # three pairs, two distinct references
    templates = benchmark_templates(R_ref[pair_ref], level=0)
    queries = ref_latents(3, seed=5)
    banks = build_reference_banks(unet, refs[pair_ref], templates, group_key=pair_ref)
    assert banks.bank.batch_size == 2 and banks.inverse.tolist() == [1, 0, 1]
    out = match_pairs(banks, queries, k=4)
    for b in range(3):
        alone = build_reference_banks(unet, refs[pair_ref[b : b + 1]], _templates_of_pair(templates, b))
        single = match(queries[b : b + 1], alone.bank, k=4)
        torch.testing.assert_close(out.prob[b], single.prob[0])
        torch.testing.assert_close(out.topk_R[b], single.topk_R[0])
        assert out.topk_idx[b].tolist() == single.topk_idx[0].tolist()
        m = int(single.ambiguity.num_modes[0])
        assert out.ambiguity.mode_indices[b, :m].tolist() == single.ambiguity.mode_indices[0, :m].tolist()
        assert (out.ambiguity.mode_indices[b, m:] == -1).all()


def _templates_of_pair(templates, b):  # noqa: N802 - the templates of pair b alone
    from nope_pl.retrieval.bank import TemplateSet

    return TemplateSet(templates.R_templates[b : b + 1], templates.directions)


def test_std_scale_widens_the_hypotheses_around_the_same_mean():
    est = ElevationEstimate(elevation_deg=torch.tensor([40.0]), std_deg=torch.tensor([5.0]),
                            prob=torch.zeros(1, 18))
    wide, log_w = est.hypotheses(std_scale=2.5)
    s3 = 3 ** 0.5
    torch.testing.assert_close(wide[0], torch.tensor([40.0, 40 - 12.5 * s3, 40 + 12.5 * s3]))
    torch.testing.assert_close(log_w, est.hypotheses()[1])  # the same weights
    with pytest.raises(ValueError, match="std_scale 0"):
        est.hypotheses(std_scale=0)


def test_a_template_prior_multiplies_the_posterior_of_every_hypothesis():
    """``log_prior`` (B, N): evidence about the template direction from elsewhere (the query's
    estimated elevation) multiplies ``w_h exp(-d_hj / T)`` for every hypothesis alike; the
    plain matcher takes the same prior and ranks its top-k by the posterior."""
    gen = torch.Generator().manual_seed(5)
    lat = [torch.randn(N, *SHAPE, generator=gen) for _ in range(2)]
    R = [torch.stack([_rotz(10 * j + 100 * h) for j in range(N)]) for h in range(2)]
    query = torch.randn(2, *SHAPE, generator=gen)
    log_w = torch.tensor([0.6, 0.4]).log()
    prior = torch.randn(2, N, generator=gen) * 3
    out = match_pairs_marginal([_banks(lat[0], R[0]), _banks(lat[1], R[1])], log_w, query, k=3,
                               temperature=0.5, log_prior=prior)
    plain = match_pairs(_banks(lat[0], R[0]), query, k=3, temperature=0.5, log_prior=prior)
    for b in range(2):
        d = torch.stack([((query[b] - lat[h]) ** 2).flatten(1).mean(-1) for h in range(2)])  # (2, N)
        joint = torch.tensor([0.6, 0.4])[:, None] * torch.exp(-d / 0.5) * prior[b].exp()[None]
        torch.testing.assert_close(out.prob[b], joint.sum(0) / joint.sum(), rtol=1e-5, atol=1e-6)
        one = torch.exp(-d[0] / 0.5) * prior[b].exp()
        one = one / one.sum()
        torch.testing.assert_close(plain.prob[b], one, rtol=1e-5, atol=1e-6)
        order = one.argsort(descending=True)[:3]
        assert plain.topk_idx[b].tolist() == order.tolist()
        torch.testing.assert_close(plain.topk_scores[b], one[order])
    zero = match_pairs(_banks(lat[0], R[0]), query, k=3, temperature=0.5, log_prior=torch.zeros(2, N))
    none = match_pairs(_banks(lat[0], R[0]), query, k=3, temperature=0.5)
    torch.testing.assert_close(zero.prob, none.prob)
    assert zero.topk_idx.tolist() == none.topk_idx.tolist()
