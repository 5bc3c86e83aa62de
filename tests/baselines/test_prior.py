"""Prior-only baselines: the identity answer's error is the relative rotation's angle; random
templates come from the benchmark grid and are reproducible per pair."""

import dataclasses

import pytest
import torch

from nope_pl.lit.prior import PriorBaselineModule
from nope_pl.metrics import geodesic_error_deg
from nope_pl.retrieval import benchmark_templates


def _reverse(batch):
    return dataclasses.replace(
        batch, **{f.name: getattr(batch, f.name).flip(0) for f in dataclasses.fields(batch)
                  if isinstance(getattr(batch, f.name), torch.Tensor)}
    )


def test_identity_error_is_the_angle_of_the_relative_rotation(pair_batch):
    model = PriorBaselineModule("identity")
    prediction = model.predict_topk(pair_batch, 3)
    assert prediction.R_topk.shape == (4, 3, 3, 3)
    errors = model.errors_deg(pair_batch, prediction)
    expected = geodesic_error_deg(torch.eye(3).expand(4, 3, 3), pair_batch.R_query_ref)
    torch.testing.assert_close(errors, expected[:, None].expand(4, 3), atol=1e-3, rtol=0)


def test_random_templates_are_distinct_grid_members_and_reproducible_per_pair(pair_batch):
    model = PriorBaselineModule("random_template", template_level=0, seed=3)
    R = model.predict_topk(pair_batch, 5).R_topk  # (4, 5, 3, 3)
    grid = benchmark_templates(pair_batch.R_ref, 0).R_templates  # (4, 25, 3, 3)
    distance = (R[:, :, None] - grid[:, None]).flatten(-2).norm(dim=-1)  # (4, 5, 25)
    members = distance.argmin(-1)
    assert torch.all(distance.min(-1).values < 1e-5)
    assert all(len(set(row.tolist())) == 5 for row in members)  # distinct templates
    again = model.predict_topk(_reverse(pair_batch), 5).R_topk.flip(0)  # other batch order
    torch.testing.assert_close(again, R)
    other_seed = PriorBaselineModule("random_template", template_level=0, seed=4)
    assert not torch.allclose(other_seed.predict_topk(pair_batch, 5).R_topk, R)


def test_bad_kind_and_training_give_clear_errors(pair_batch):
    with pytest.raises(ValueError, match="kind must be"):
        PriorBaselineModule("mean")
    with pytest.raises(RuntimeError, match="nothing to train"):
        PriorBaselineModule().training_step(pair_batch, 0)
