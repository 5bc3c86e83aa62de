"""Ambiguity: entropy and distinct modes of the pose distribution on the viewpoint sphere.

Mode rule (``AmbiguityConfig`` defaults): neighbours = the icosphere 1-ring (angle < 1.5 x
median spacing); a mode is a local maximum whose 1-ring mass is >= 0.25 x the strongest one's,
more than 30 degrees from any stronger mode. A symmetric object gives one mode per symmetric
view; an asymmetric one gives one mode.
"""

from __future__ import annotations

import math

import pytest
import torch
import trimesh
from retrieval_fakes import LATENT_SHAPE

from nope_pl.geometry import (
    rotation_about_axis,
    spherical_from_direction,
    template_rotations,
    viewpoint_directions,
)
from nope_pl.geometry.viewpoints import EQUATOR_TOL
from nope_pl.retrieval import (
    AmbiguityConfig,
    benchmark_templates,
    build_template_bank,
    match,
    summarize_ambiguity,
    viewpoint_graph,
)


def _edges(graph) -> set[tuple[int, int]]:
    nbr, valid = graph.neighbours[0], graph.valid[0]
    return {
        (min(i, j), max(i, j))
        for i in range(nbr.shape[0])
        for j, ok in zip(nbr[i].tolist(), valid[i].tolist(), strict=True)
        if ok
    }


@pytest.mark.parametrize("level", [0, 1, 2])
@pytest.mark.parametrize("hemisphere", ["full", "upper"])
def test_neighbour_graph_is_the_icosphere_mesh(level, hemisphere):
    """The angle rule recovers exactly the edges of the subdivided icosahedron (its 1-ring)."""
    mesh = trimesh.creation.icosphere(subdivisions=level + 1)
    z = torch.as_tensor(mesh.vertices[:, 2] / (mesh.vertices**2).sum(1) ** 0.5)
    keep = z >= -EQUATOR_TOL if hemisphere == "upper" else torch.ones_like(z, dtype=torch.bool)
    new_index = torch.cumsum(keep.long(), 0) - 1
    expected = {
        (int(new_index[a]), int(new_index[b]))
        for a, b in mesh.edges_unique.tolist()
        if keep[a] and keep[b]
    }
    graph = viewpoint_graph(viewpoint_directions(level, hemisphere))
    assert _edges(graph) == {(min(a, b), max(a, b)) for a, b in expected}


def _bumps(directions, centres, weights, kappa=60.0):
    """(1, N) mixture of von Mises-Fisher-like bumps at unit ``centres``."""
    logits = torch.stack([kappa * (directions @ c) for c in centres])  # (C, N)
    p = (torch.tensor(weights)[:, None] * torch.softmax(logits, -1)).sum(0)
    return (p / p.sum()).unsqueeze(0)


def _unit(azimuth_deg, elevation_deg):
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    return torch.tensor([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


D2 = viewpoint_directions(2, "upper")


def test_one_bump_is_one_mode_two_separated_bumps_are_two():
    one = summarize_ambiguity(_bumps(D2, [_unit(30, 40)], [1.0]), D2)
    assert one.num_modes.tolist() == [1] and not one.is_ambiguous.item()
    assert one.mode_indices[0, 0] == int((D2 @ _unit(30, 40)).argmax())
    two = summarize_ambiguity(_bumps(D2, [_unit(30, 40), _unit(210, 40)], [1.0, 0.8]), D2)
    assert two.num_modes.tolist() == [2] and two.is_ambiguous.item()
    # strongest first, at the bump centres
    assert two.mode_indices[0].tolist() == [
        int((D2 @ _unit(30, 40)).argmax()),
        int((D2 @ _unit(210, 40)).argmax()),
    ]
    assert two.mode_mass[0, 0] >= two.mode_mass[0, 1] > 0


def test_close_or_weak_bumps_are_not_separate_modes():
    close = _bumps(D2, [_unit(30, 40), _unit(50, 40)], [1.0, 1.0], kappa=400.0)  # 15 deg apart
    assert summarize_ambiguity(close, D2).num_modes.item() == 1
    assert summarize_ambiguity(close, D2, AmbiguityConfig(min_separation_deg=10)).num_modes == 2
    weak = _bumps(D2, [_unit(30, 40), _unit(210, 40)], [1.0, 0.1])  # below 0.25 of the top mode
    assert summarize_ambiguity(weak, D2).num_modes.item() == 1
    assert summarize_ambiguity(weak, D2, AmbiguityConfig(min_relative_mass=0.05)).num_modes == 2


def test_a_ring_of_equal_probability_is_ambiguous():
    """A continuous symmetry (a bottle seen from 45 degrees elevation at any azimuth)."""
    _, polar = spherical_from_direction(D2)
    p = torch.softmax(-((torch.rad2deg(polar) - 45.0) ** 2) / 20.0, 0).unsqueeze(0)
    summary = summarize_ambiguity(p, D2)
    assert summary.num_modes.item() >= 3 and summary.is_ambiguous.item()


def test_entropy_uniform_and_one_hot():
    N = D2.shape[0]
    p = torch.stack(
        [torch.full((N,), 1.0 / N), torch.nn.functional.one_hot(torch.tensor(5), N).float()]
    )
    summary = summarize_ambiguity(p, D2)
    torch.testing.assert_close(summary.entropy, torch.tensor([math.log(N), 0.0]))
    torch.testing.assert_close(summary.normalized_entropy, torch.tensor([1.0, 0.0]))
    assert summary.num_modes[1] == 1 and summary.mode_indices[1, 0] == 5
    flagged = summarize_ambiguity(p, D2, AmbiguityConfig(max_normalized_entropy=0.9))
    assert flagged.is_ambiguous[0] and not flagged.is_ambiguous[1]


def test_modes_are_padded_and_rotation_invariant():
    """Per-item direction grids (B, N, 3) give the same modes as the shared grid rotated."""
    p = torch.cat(
        [_bumps(D2, [_unit(30, 40)], [1.0]), _bumps(D2, [_unit(30, 40), _unit(210, 40)], [1, 1])]
    )
    shared = summarize_ambiguity(p, D2)
    assert shared.mode_indices.shape == (2, 2) and shared.mode_indices[0, 1] == -1
    assert shared.mode_mass[0, 1] == 0
    R = rotation_about_axis(
        torch.tensor([[1.0, 2.0, 3.0], [0.0, -1.0, 0.5]]), torch.tensor([0.7, 2.0])
    )
    rotated = summarize_ambiguity(p, D2 @ R.transpose(-1, -2))
    assert torch.equal(rotated.num_modes, shared.num_modes)
    assert torch.equal(rotated.mode_indices, shared.mode_indices)


# ---- the constructed case, end to end: a symmetric object through bank + matching ----------

R_REF = template_rotations(2)[150]  # a benchmark reference camera
GT = [i for i, d in enumerate(D2.tolist()) if 40 <= math.degrees(math.acos(d[2])) <= 85][::40]


def _match_queries_at(unet, ref_latents, gt):
    """Queries taken exactly at templates ``gt`` of one reference (one object per query)."""
    templates = benchmark_templates(R_REF.expand(len(gt), 3, 3), level=2)
    bank = build_template_bank(
        unet, ref_latents(len(gt)), templates.R_templates, templates.directions
    )
    query = bank.latents[torch.arange(len(gt)), torch.tensor(gt)]
    query = query + 0.01 * torch.randn(query.shape, generator=torch.Generator().manual_seed(0))
    return match(query, bank)


def test_asymmetric_object_has_one_mode(fake_unet, ref_latents):
    result = _match_queries_at(fake_unet(), ref_latents, GT)
    assert result.pred_idx.tolist() == GT
    assert result.ambiguity.num_modes.tolist() == [1] * len(GT)
    assert not result.ambiguity.is_ambiguous.any()


def test_object_symmetric_under_half_turn_has_two_modes(fake_unet, ref_latents):
    """Views related by 180 degrees about the object's up axis have identical latents, so the
    distribution has two equal modes: the true view and its half-turn partner."""
    up_in_ref_frame = R_REF[:, 2]  # object +z seen from the reference camera
    result = _match_queries_at(fake_unet(up_in_ref_frame, order=2), ref_latents, GT)
    assert result.ambiguity.num_modes.tolist() == [2] * len(GT)
    assert result.ambiguity.is_ambiguous.all()
    half_turn = D2 * torch.tensor([-1.0, -1.0, 1.0])
    for b, gt in enumerate(GT):
        partner = int((D2 @ half_turn[gt]).argmax())
        assert set(result.ambiguity.mode_indices[b].tolist()) == {gt, partner}


def test_object_with_threefold_symmetry_has_three_modes(fake_unet, ref_latents):
    """The grid is not 3-fold symmetric: two of the modes fall between templates, and still
    count (mode mass includes the neighbours)."""
    result = _match_queries_at(fake_unet(R_REF[:, 2], order=3), ref_latents, GT)
    assert result.ambiguity.num_modes.tolist() == [3] * len(GT)


def test_latent_shape_of_fake(fake_unet, ref_latents):
    out = fake_unet()(ref_latents(2), template_rotations(0)[:2])
    assert out.shape == (2, *LATENT_SHAPE)


def _about(axis: list[float], degrees: list[float]) -> torch.Tensor:
    angles = torch.deg2rad(torch.tensor(degrees, dtype=torch.float64))
    return rotation_about_axis(torch.tensor(axis, dtype=torch.float64).expand(len(degrees), 3), angles).float()


def test_distinct_candidates_skips_neighbours_of_better_ones():
    """k hypotheses at least 30 degrees apart (geodesic), best first: 0, 40 and 90 degrees
    about z from a ranking 0, 10, 40, 45, 90, 100; the top-1 is always the first."""
    from nope_pl.retrieval.ambiguity import distinct_candidates

    R = _about([0, 0, 1], [0, 10, 40, 45, 90, 100])[None]
    assert distinct_candidates(R, 3).tolist() == [[0, 2, 4]]
    assert distinct_candidates(R, 1).tolist() == [[0]]
    # 44 degrees apart: 40 is too close to 0, 45 is not; 90 is 45 from 45
    assert distinct_candidates(R, 3, min_separation_deg=44).tolist() == [[0, 3, 4]]
    # 50 degrees apart: only 0 and 90; the best remaining one (10) fills the third place
    assert distinct_candidates(R, 3, min_separation_deg=50).tolist() == [[0, 4, 1]]


def test_distinct_candidates_fill_up_in_rank_order_and_match_a_brute_force_loop():
    """Fewer than k distinct: the best remaining fill the list in rank order. On random
    rankings the vectorised greedy equals a per-pair loop with the angle of R_i^T R_j."""
    from nope_pl.retrieval.ambiguity import distinct_candidates

    R = _about([1, 0, 0], [0, 5, 10, 15, 50])[None]
    assert distinct_candidates(R, 3).tolist() == [[0, 4, 1]]
    g = torch.Generator().manual_seed(3)
    q = torch.nn.functional.normalize(torch.randn(4, 12, 4, generator=g), dim=-1)  # quaternions
    w, x, y, z = q.unbind(-1)
    R = torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                     2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                     2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1).view(4, 12, 3, 3)
    got = distinct_candidates(R, 5, min_separation_deg=60)
    for b in range(4):
        kept: list[int] = []
        for m in range(12):
            # the angle between two rotations from their quaternions: 2 acos |<q_i, q_j>|
            far = all(math.degrees(2 * math.acos(min(1.0, abs(float(q[b, m] @ q[b, j]))))) >= 60 for j in kept)
            if far and len(kept) < 5:
                kept.append(m)
        expected = kept + [m for m in range(12) if m not in kept][: 5 - len(kept)]
        assert got[b].tolist() == expected
    with pytest.raises(ValueError, match="k must be in"):
        distinct_candidates(R, 13)


def test_distinct_confidence_is_the_latent_distance_gap():
    """log p = -d / T + const (a softmax of the negated distances), so T * (log p(top-1) -
    log p(alternative)) is d(alternative) - d(top-1): the gap in the ranking's own units,
    whatever T; pose.json's "confidence"."""
    from nope_pl.retrieval.ambiguity import distinct_confidence

    d = torch.tensor([[0.30, 0.10, 0.25, 0.90], [1.0, 2.0, 4.0, 3.0]])
    T = torch.tensor([0.05, 0.7])
    log_p = torch.log_softmax(-d / T[:, None], dim=-1)
    idx = torch.tensor([[1, 2], [0, 3]])  # the top-1 then its best distinct alternative
    expected = torch.tensor([0.25 - 0.10, 3.0 - 1.0])
    assert torch.allclose(distinct_confidence(log_p, idx, T), expected, atol=1e-5)
    assert torch.allclose(distinct_confidence(log_p, idx, 0.7)[1], expected[1], atol=1e-5)
    with pytest.raises(ValueError, match="distinct_idx"):
        distinct_confidence(log_p, idx[:, :1], T)
