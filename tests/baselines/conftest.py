"""Synthetic PairBatch tensors for the baseline tests (no renderer, no dataset on disk)."""

from __future__ import annotations

import pytest
import torch

from nope_pl.data.batch import PairBatch
from nope_pl.geometry import relative_rotation, sample_upper_hemisphere_poses


def make_pair_batch(batch_size: int, image_size: int, seed: int = 0) -> PairBatch:
    """Random images over a black background and random benchmark-like camera rotations."""
    g = torch.Generator().manual_seed(seed)
    R_ref = sample_upper_hemisphere_poses(batch_size, 2.0, generator=g, dtype=torch.float32)
    R_query = sample_upper_hemisphere_poses(batch_size, 2.0, generator=g, dtype=torch.float32)
    R_ref, R_query = R_ref[:, :3, :3], R_query[:, :3, :3]
    H = W = image_size
    mask = torch.zeros(2, batch_size, 1, H, W)
    mask[..., H // 4 : 3 * H // 4, W // 4 : 3 * W // 4] = 1.0
    images = torch.rand(2, batch_size, 3, H, W, generator=g) * mask
    return PairBatch(
        ref_image=images[0],
        query_image=images[1],
        ref_mask=mask[0],
        query_mask=mask[1],
        R_ref=R_ref,
        R_query=R_query,
        R_query_ref=relative_rotation(R_query, R_ref),
        category_idx=torch.zeros(batch_size, dtype=torch.long),
        object_idx=torch.arange(batch_size),
        view_idx=torch.stack([torch.zeros(batch_size), torch.full((batch_size,), 5)], 1).long(),
        symmetry_kind=torch.zeros(batch_size, dtype=torch.long),
        symmetry_axis=torch.tensor([0.0, 0.0, 1.0]).expand(batch_size, 3).clone(),
        symmetry_order=torch.ones(batch_size, dtype=torch.long),
    )


@pytest.fixture
def pair_batch_factory():
    """``make_pair_batch(batch_size, image_size, seed=0) -> PairBatch``."""
    return make_pair_batch


@pytest.fixture
def pair_batch() -> PairBatch:
    return make_pair_batch(batch_size=4, image_size=64)
