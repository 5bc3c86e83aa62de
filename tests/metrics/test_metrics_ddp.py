"""PoseErrorMetric under DDP gives exactly the single-process figures.

Two processes (gloo, loopback only) hold uneven shards; each updates with its own samples and
``compute()`` must return, on every rank, exactly what one process computes on all the data:
the gathered states are the union of the samples (no padding duplicates), and the median is
taken over that union (not a mean of per-rank medians). One scenario leaves a rank without
any sample at all.
"""

from __future__ import annotations

import datetime
import math
import os
import socket
import time

import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from nope_pl.metrics import PoseErrorMetric, PoseErrorResult

CATEGORIES = ["bottle", "mug", "train", "empty"]
TOPK = (1, 3)
WORLD_SIZE = 2
# scenario -> per rank, the sizes of the batches it updates with
SHARDS = {"uneven_7_4": ([3, 4], [4]), "rank1_empty": ([5, 6], [])}


def _scenario_data(scenario: str) -> tuple[torch.Tensor, torch.Tensor]:
    """All samples of a scenario, in rank order: (N, K) errors and (N,) categories."""
    n = sum(sum(sizes) for sizes in SHARDS[scenario])
    g = torch.Generator().manual_seed(len(scenario))
    errors = torch.rand(n, 4, generator=g) * 60  # (N, K) degrees
    errors[0, 0] = 30.0  # exactly on a threshold
    category = torch.randint(0, 3, (n,), generator=g)  # "empty" never occurs
    return errors, category


def _batches(scenario: str, rank: int):
    errors, category = _scenario_data(scenario)
    start = sum(sum(sizes) for sizes in SHARDS[scenario][:rank])
    for size in SHARDS[scenario][rank]:
        yield errors[start : start + size], category[start : start + size]
        start += size


def _worker(rank: int, port: int, out_dir: str) -> None:
    os.environ["GLOO_SOCKET_IFNAME"] = "lo"  # loopback only
    dist.init_process_group(
        "gloo",
        init_method=f"tcp://127.0.0.1:{port}",
        rank=rank,
        world_size=WORLD_SIZE,
        timeout=datetime.timedelta(seconds=60),
    )
    try:
        results = {}
        for scenario in SHARDS:
            metric = PoseErrorMetric(CATEGORIES, topk=TOPK)
            for errors, category in _batches(scenario, rank):
                metric.update(errors, category)
            results[scenario] = _figures(metric.compute())
        torch.save(results, os.path.join(out_dir, f"rank{rank}.pt"))
    finally:
        dist.destroy_process_group()


def _free_loopback_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _figures(result: PoseErrorResult) -> dict[str, float]:
    """Every median and accuracy, and every sample count (duplicates would change those)."""
    figures = result.to_flat_dict(include_empty=True)
    groups = {**result.per_category, "overall": result.overall}
    for group, by_k in groups.items():
        for k, stats in by_k.items():
            figures[f"{group}/top{k}/count"] = float(stats.count)
    return figures


def _single_process(scenario: str) -> dict[str, float]:
    metric = PoseErrorMetric(CATEGORIES, topk=TOPK)
    metric.update(*_scenario_data(scenario))
    return _figures(metric.compute())


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def test_ddp_two_processes_uneven_shards_equal_single_process(tmp_path):
    context = mp.spawn(
        _worker, args=(_free_loopback_port(), str(tmp_path)), nprocs=WORLD_SIZE, join=False
    )
    deadline = time.monotonic() + 120  # a hung collective must fail the test, not stall CI
    while not context.join(timeout=1):  # re-raises a worker's exception
        if time.monotonic() > deadline:
            for process in context.processes:
                process.kill()
            pytest.fail("DDP workers did not finish in time")
    for rank in range(WORLD_SIZE):
        results = torch.load(tmp_path / f"rank{rank}.pt")
        for scenario in SHARDS:
            expected, got = _single_process(scenario), results[scenario]
            assert got.keys() == expected.keys()
            mismatched = {k: (got[k], expected[k]) for k in got if not _same(got[k], expected[k])}
            assert not mismatched, f"rank {rank}, {scenario}: {mismatched}"
            n_total = sum(sum(sizes) for sizes in SHARDS[scenario])
            assert got["overall/top1/count"] == n_total  # 11: every sample once
