"""Evaluation sampler for DDP that neither pads nor repeats samples.

Lightning's default DistributedSampler pads every rank to the same length with duplicated
samples, which biases medians and accuracies. This sampler gives each rank one contiguous,
possibly uneven shard, so pairs that share a reference stay together (template banks are
reused) and the union of shards is exactly the dataset. Metrics gather per-sample states, so
uneven shards are fine for evaluation (never use it for training).
"""

from __future__ import annotations

from collections.abc import Iterator

import torch.distributed as dist
from torch.utils.data import Dataset, DistributedSampler

__all__ = ["ContiguousDistributedSampler", "shard_bounds"]


def shard_bounds(n: int, num_replicas: int, rank: int) -> tuple[int, int]:
    """[start, stop) of rank's contiguous shard; sizes differ by at most one."""
    base, extra = divmod(n, num_replicas)
    start = rank * base + min(rank, extra)
    return start, start + base + (1 if rank < extra else 0)


class ContiguousDistributedSampler(DistributedSampler):
    def __init__(
        self, dataset: Dataset, num_replicas: int | None = None, rank: int | None = None
    ) -> None:
        if num_replicas is None:
            num_replicas = dist.get_world_size() if dist.is_available() and dist.is_initialized() else 1
        if rank is None:
            rank = dist.get_rank() if dist.is_available() and dist.is_initialized() else 0
        super().__init__(dataset, num_replicas=num_replicas, rank=rank, shuffle=False)
        self.start, self.stop = shard_bounds(len(dataset), num_replicas, rank)
        self.num_samples = self.stop - self.start

    def __iter__(self) -> Iterator[int]:
        return iter(range(self.start, self.stop))

    def __len__(self) -> int:
        return self.num_samples
