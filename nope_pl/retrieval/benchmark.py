"""Micro-benchmark of retrieval: predicting a template bank vs matching queries against it.

The paper's runtime (one V100, 342 templates, 4x32x32 latents): 1.01 s to predict the template
latents of one reference, 0.18 s for the nearest-neighbour search.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import torch

from nope_pl.geometry.rotations import rotation_6d_to_matrix
from nope_pl.retrieval.bank import (
    DEFAULT_CHUNK_SIZE,
    UNetCallable,
    benchmark_templates,
    build_template_bank,
)
from nope_pl.retrieval.matching import match, squared_l2_distances

__all__ = ["PAPER_RUNTIME_S", "benchmark_retrieval"]

#: The paper's figures on one V100 (seconds per reference).
PAPER_RUNTIME_S = {"bank": 1.01, "neighbour_search": 0.18}


def _timed(fn: Callable[[], object], device: torch.device, repeats: int, warmup: int) -> float:
    """Median wall-clock seconds of ``fn()`` over ``repeats`` runs after ``warmup`` runs."""
    times = []
    for i in range(warmup + repeats):
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        start = time.perf_counter()
        fn()
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        if i >= warmup:
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def benchmark_retrieval(
    unet: UNetCallable,
    latent_shape: tuple[int, int, int] = (4, 32, 32),
    n_templates: int | None = None,
    batch: int = 1,
    chunk_size: int | None = DEFAULT_CHUNK_SIZE,
    dtype: torch.dtype | None = None,
    device: torch.device | str = "cpu",
    repeats: int = 3,
    warmup: int = 1,
    k: int = 5,
    verbose: bool = True,
) -> dict:
    """Time bank prediction and matching separately, on random latents.

    Args:
        unet: ``unet(ref_latent (M, c, h, w), R_query_ref (M, 3, 3)) -> (M, c, h, w)``, on
            ``device``, in eval mode.
        latent_shape: (c, h, w) of one latent.
        n_templates: number of templates; None uses the level-2 upper-hemisphere grid (337).
        batch: references (and queries) per call.
        chunk_size, dtype: as in :func:`build_template_bank`.
        device: where tensors are created.
        repeats, warmup: timed and untimed runs; the median is reported.

    Returns:
        dict with the configuration and, in seconds per call (``batch`` references):
        ``bank_s`` (U-Net predictions), ``distances_s`` (the neighbour search alone),
        ``match_s`` (distances + distribution + top-k + ambiguity), plus ``bank_items_per_s``.
    """
    device = torch.device(device)
    gen = torch.Generator().manual_seed(0)
    R_ref = rotation_6d_to_matrix(torch.randn(batch, 6, generator=gen))
    if n_templates is None:
        templates = benchmark_templates(R_ref, level=2)
        R_templates, directions = templates.R_templates, templates.directions
    else:
        R_templates = rotation_6d_to_matrix(torch.randn(batch, n_templates, 6, generator=gen))
        directions = None
    ref_latent = torch.randn(batch, *latent_shape, generator=gen).to(device)
    query_latent = torch.randn(batch, *latent_shape, generator=gen).to(device)
    R_templates = R_templates.to(device)
    directions = directions.to(device) if directions is not None else None

    def build():
        return build_template_bank(
            unet, ref_latent, R_templates, directions, chunk_size, dtype, device
        )

    bank = build()
    N = bank.num_templates
    bank_s = _timed(build, device, repeats, warmup)
    distances_s = _timed(
        lambda: squared_l2_distances(query_latent, bank.latents, "mean", bank.sq_norms),
        device,
        repeats,
        warmup,
    )
    match_s = _timed(lambda: match(query_latent, bank, k=k), device, repeats, warmup)
    result = {
        "device": str(device),
        "dtype": str(dtype or torch.float32).replace("torch.", ""),
        "latent_shape": tuple(latent_shape),
        "n_templates": N,
        "batch": batch,
        "chunk_size": chunk_size,
        "bank_s": bank_s,
        "bank_items_per_s": batch * N / bank_s,
        "distances_s": distances_s,
        "match_s": match_s,
    }
    if verbose:
        c, h, w = latent_shape
        print(
            f"retrieval benchmark: {batch} reference(s) x {N} templates, latent {c}x{h}x{w}, "
            f"{result['dtype']} on {device}, chunk {chunk_size}"
        )
        print(
            f"  template bank   {bank_s:9.4f} s  ({batch * N / bank_s:,.0f} U-Net items/s)"
            f"   paper: {PAPER_RUNTIME_S['bank']} s per reference (V100)"
        )
        print(
            f"  distances       {distances_s:9.4f} s"
            f"   paper neighbour search: {PAPER_RUNTIME_S['neighbour_search']} s (V100)"
        )
        print(f"  full match      {match_s:9.4f} s  (distances + distribution + top-k + modes)")
    return result
