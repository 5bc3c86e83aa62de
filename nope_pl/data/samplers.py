"""Samplers: evaluation shards that neither pad nor repeat, training order that resumes.

Evaluation: Lightning's default DistributedSampler pads every rank to the same length with
duplicated samples, which biases medians and accuracies. :class:`ContiguousDistributedSampler`
gives each rank one contiguous, possibly uneven shard, so pairs that share a reference stay
together (template banks are reused) and the union of shards is exactly the dataset. Metrics
gather per-sample states, so uneven shards are fine for evaluation (never use it for training).

Training: :class:`ResumableShuffleSampler` draws each epoch's order from ``(seed, epoch)``
alone and :class:`ResumableDataLoader` records how far the epoch got, so a run killed
mid-epoch and resumed from its checkpoint trains on exactly the batches it would have.
"""

from __future__ import annotations

from collections.abc import Iterator

import torch.distributed as dist
from torch.utils.data import DataLoader, Dataset, DistributedSampler

__all__ = [
    "ContiguousDistributedSampler",
    "ResumableDataLoader",
    "ResumableShuffleSampler",
    "shard_bounds",
]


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


class ResumableShuffleSampler(DistributedSampler):
    """Shuffled training order that a run resumed mid-epoch can continue exactly.

    One process: the order of ``torch.utils.data.RandomSampler`` (each epoch's permutation
    drawn from a seed taken from the global RNG when the epoch starts), so seeded runs train on
    the same batches as before. Under DDP: the order of Lightning's ``DistributedSampler``
    (``seed + epoch``, padded to equal shards). Either way the epoch's seed is recorded; after
    :meth:`resume` the next iteration reuses it and leaves out the samples this rank already
    trained on, so a resumed run sees exactly the batches an uninterrupted one would. It is a
    ``DistributedSampler``, so Lightning keeps it under DDP instead of wrapping it.
    """

    def __init__(
        self, dataset: Dataset, seed: int = 0, num_replicas: int | None = None, rank: int | None = None
    ) -> None:
        if num_replicas is None:
            num_replicas = dist.get_world_size() if dist.is_available() and dist.is_initialized() else 1
        if rank is None:
            rank = dist.get_rank() if dist.is_available() and dist.is_initialized() else 0
        super().__init__(dataset, num_replicas=num_replicas, rank=rank, shuffle=True, seed=seed)
        if num_replicas == 1:
            self.num_samples = self.total_size = len(dataset)  # no padding: RandomSampler's order
        self.epoch_seed: int | None = None  # seed of the current epoch's permutation
        self._resume: tuple[int, int] | None = None  # (epoch seed, samples to skip)

    def resume(self, epoch_seed: int, skip_samples: int) -> None:
        """Continue an epoch: permutation of ``epoch_seed``, its first ``skip_samples`` left out."""
        self._resume = (int(epoch_seed), max(0, int(skip_samples)))

    def __iter__(self) -> Iterator[int]:
        import torch

        resume, self._resume = self._resume, None
        skip = resume[1] if resume is not None else 0
        if self.num_replicas == 1:
            if resume is not None:
                self.epoch_seed = resume[0]
            else:  # exactly RandomSampler's draw
                self.epoch_seed = int(torch.empty((), dtype=torch.int64).random_().item())
            g = torch.Generator()
            g.manual_seed(self.epoch_seed)
            order = torch.randperm(len(self.dataset), generator=g).tolist()
        else:
            self.epoch_seed = self.seed + self.epoch
            order = list(super().__iter__())
        return iter(order[skip:])


class ResumableDataLoader(DataLoader):
    """A training ``DataLoader`` over a :class:`ResumableShuffleSampler` that Lightning saves
    and restores with the loop state (it implements ``state_dict`` / ``load_state_dict``).

    ``batches_done`` (a callable, the trainer's count of training batches processed in the
    current epoch) is what the state records: batches *trained on*, not batches fetched.
    """

    def __init__(self, *args, batches_done=None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if not isinstance(self.sampler, ResumableShuffleSampler):
            raise TypeError("ResumableDataLoader needs a ResumableShuffleSampler as its sampler")
        self._batches_done = batches_done

    def state_dict(self) -> dict:
        done = int(self._batches_done()) if self._batches_done is not None else 0
        seed = self.sampler.epoch_seed
        return {"epoch_seed": None if seed is None else int(seed), "batches_done": done,
                "batch_size": int(self.batch_size or 1), "num_replicas": self.sampler.num_replicas}

    def load_state_dict(self, state: dict) -> None:
        seed, done = state.get("epoch_seed"), int(state.get("batches_done", 0))
        if (seed is None or done == 0 or done >= len(self)
                or state.get("num_replicas") != self.sampler.num_replicas):
            return  # at an epoch boundary, or another world size: nothing to continue
        self.sampler.resume(seed, done * int(state.get("batch_size", 1)))
