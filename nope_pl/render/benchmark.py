"""Throughput of the dataset writer: generate + render + write, images per second.

``python -m nope_pl.render.benchmark`` prints a markdown table (the figures in
docs/render.md); :func:`benchmark_render` returns the numbers for other tools.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

__all__ = ["benchmark_render", "main"]


def benchmark_render(
    image_sizes: tuple[int, ...] | list[int] = (128, 256),
    objects: int | None = None,
    workers: int = 2,
    supersample: int = 2,
    objects_per_category: int | None = None,
    verbose: bool = True,
) -> list[dict]:
    """Time :func:`render_dataset` (train + unseen splits, fresh folder) at each image size.

    Args:
        image_sizes: square image sides to time.
        objects: total objects per size, spread evenly over the 23 categories (rounded up to
            whole objects per category); default 3 per category (69 objects, 690 images).
        workers: worker processes.
        objects_per_category: alternative to ``objects``.
        verbose: print the markdown table.

    Returns:
        one dict per size: image_size, workers, images, seconds, images_per_s.
    """
    from nope_pl.render.dataset import NUM_QUERY_VIEWS, NUM_REF_VIEWS, render_dataset

    if objects_per_category is None:
        objects_per_category = 3 if objects is None else max(1, math.ceil(objects / 23))
    rows = []
    for size in image_sizes:
        tmp = Path(tempfile.mkdtemp(prefix=f"nope_render_bench_{size}_"))
        try:
            counts = {"train": objects_per_category, "unseen": objects_per_category}
            t0 = time.perf_counter()
            render_dataset(
                tmp,
                counts,
                image_size=size,
                workers=workers,
                supersample=supersample,
                progress=False,
            )
            seconds = time.perf_counter() - t0
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        n_images = 23 * objects_per_category * (NUM_REF_VIEWS + NUM_QUERY_VIEWS)
        rows.append(
            {
                "image_size": size,
                "workers": workers,
                "images": n_images,
                "seconds": seconds,
                "images_per_s": n_images / seconds,
            }
        )
    if verbose:
        print(format_table(rows))
    return rows


def format_table(rows: list[dict]) -> str:
    lines = [
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs "
        "(generate + render + write PNGs, fresh folder)",
        "| image size | workers | images | seconds | images/s |",
        "|---:|---:|---:|---:|---:|",
    ]
    lines += [
        f"| {r['image_size']} | {r['workers']} | {r['images']} | {r['seconds']:.1f} "
        f"| {r['images_per_s']:.0f} |"
        for r in rows
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m nope_pl.render.benchmark")
    p.add_argument("--image-sizes", type=int, nargs="+", default=[128, 256])
    p.add_argument("--objects-per-category", type=int, default=3)
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args(argv)
    benchmark_render(
        tuple(a.image_sizes), workers=a.workers, objects_per_category=a.objects_per_category
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
