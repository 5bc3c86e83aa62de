"""Evaluation shards under DDP: no padding, no duplicates, contiguous."""

import pytest

from nope_pl.data.samplers import ContiguousDistributedSampler


@pytest.mark.parametrize("n,world", [(11, 2), (25, 3), (3, 4), (100, 8)])
def test_shards_partition_the_dataset_exactly(n, world):
    data = list(range(n))
    shards = [list(ContiguousDistributedSampler(data, world, r)) for r in range(world)]
    assert sum(shards, []) == data  # union in order, nothing padded or repeated
    assert max(map(len, shards)) - min(map(len, shards)) <= 1
    assert [len(s) for s in shards] == [len(ContiguousDistributedSampler(data, world, r)) for r in range(world)]
