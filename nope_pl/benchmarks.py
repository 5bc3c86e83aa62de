"""``python -m nope_pl benchmark``: speed figures printed side by side (never timed asserts).

- (no subcommand) the one table of side-by-side ratios (:mod:`nope_pl.benchmark_table`):
  batched vs per-template bank, neighbour search, bank memory, training throughput.

- ``runtime``: the paper's runtime table — seconds to predict the template latents of one
  reference (337 templates) and for the neighbour search — for the CPU and paper U-Nets, in
  float32 and half precision, on this machine's device. Paper (V100): 1.01 s / 0.18 s.
- ``render``: images per second for rendering + writing (see docs/render.md).
- ``allocator``: ``runtime`` twice in child processes, with and without the glibc malloc
  tuning of :mod:`nope_pl.runtime`, figures side by side.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from nope_pl.atomic import atomic_write_text
from nope_pl.runtime import BANK_DTYPES, bank_torch_dtype

__all__ = ["main"]

PAPER_RUNTIME_S = {"bank_s": 1.01, "distances_s": 0.18}


def _unet_from_yaml(path: Path):
    import yaml

    from nope_pl.models.unet import PoseConditionedUNet, UNetConfig

    fields = yaml.safe_load(path.read_text())
    return PoseConditionedUNet(UNetConfig(**fields)), fields


def runtime(args) -> int:
    from nope_pl.retrieval.benchmark import benchmark_retrieval

    device = torch.device(args.device)
    rows = []
    for config in args.unet:
        unet, fields = _unet_from_yaml(Path(config))
        unet = unet.to(device).eval()
        for dtype_name in args.dtypes:
            dtype = bank_torch_dtype(dtype_name)
            if dtype is torch.float16 and device.type == "cpu":
                continue  # no fast fp16 kernels on CPU
            shape = (fields["latent_channels"], fields["latent_size"], fields["latent_size"])
            print(f"\n{config} [{dtype_name}] latent {shape} on {device}")
            r = benchmark_retrieval(unet, shape, n_templates=None, batch=args.batch, chunk_size=args.chunk_size,
                                    dtype=dtype, device=device, repeats=args.repeats, warmup=1)
            rows.append({"unet": config, "dtype": dtype_name, "device": str(device),
                         "params_M": unet.num_parameters() / 1e6, **r})
    print("\n| U-Net | dtype | device | params (M) | template latents (s) | neighbour search (s) |")
    print("|---|---|---|---|---|---|")
    print(f"| paper | - | V100 | - | {PAPER_RUNTIME_S['bank_s']:.2f} | {PAPER_RUNTIME_S['distances_s']:.2f} |")
    for r in rows:
        print(f"| {Path(r['unet']).stem} | {r['dtype']} | {r['device']} | {r['params_M']:.1f} | "
              f"{r['bank_s']:.3f} | {r['distances_s']:.4f} |")
    if args.out:
        atomic_write_text(args.out, json.dumps(rows, indent=2, default=str))
        print(f"\nwritten to {args.out}")
    return 0


def allocator(args) -> int:
    import os
    import subprocess
    import sys
    import tempfile

    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        for tuned in ("1", "0"):
            out = Path(tmp) / f"runtime_{tuned}.json"
            cmd = [sys.executable, "-m", "nope_pl", "benchmark", "runtime", "--unet", *args.unet,
                   "--dtypes", *args.dtypes, "--device", "cpu", "--batch", str(args.batch),
                   "--chunk-size", str(args.chunk_size), "--repeats", str(args.repeats), "--out", str(out)]
            print(f"\n== NOPE_PL_MALLOC_TUNING={tuned}: {' '.join(cmd[1:])}", flush=True)
            subprocess.run(cmd, check=True, env={**os.environ, "NOPE_PL_MALLOC_TUNING": tuned})
            figures[tuned] = json.loads(out.read_text())
    print("\n| U-Net | dtype | items | malloc tuned (s) | glibc default (s) | speed-up |")
    print("|---|---|---|---|---|---|")
    for on, off in zip(figures["1"], figures["0"], strict=True):
        items = on["batch"] * on["n_templates"]
        print(f"| {Path(on['unet']).stem} | {on['dtype']} | {items} | {on['bank_s']:.3f} | "
              f"{off['bank_s']:.3f} | {off['bank_s'] / on['bank_s']:.2f}x |")
    return 0


def render(args) -> int:
    from nope_pl.render import benchmark_render

    benchmark_render(image_sizes=args.image_sizes, objects=args.objects, workers=args.workers)
    return 0


def main(argv: list[str] | None = None) -> int:
    import sys

    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        from nope_pl.benchmark_table import main as table_main

        return table_main(argv)
    p = argparse.ArgumentParser(prog="python -m nope_pl benchmark", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="what", required=True)
    r = sub.add_parser("runtime", help="template-latent prediction and neighbour search (paper's runtime table)")
    r.add_argument("--unet", nargs="+", default=["configs/model/unet_cpu.yaml", "configs/model/unet_paper.yaml"])
    r.add_argument("--dtypes", nargs="+", default=["float32", "bfloat16"], choices=BANK_DTYPES)
    r.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    r.add_argument("--chunk-size", type=int, default=337)
    r.add_argument("--batch", type=int, default=1, help="references per bank (x 337 templates)")
    r.add_argument("--repeats", type=int, default=3)
    r.add_argument("--out", default=None, help="also write the figures as JSON")
    r.set_defaults(fn=runtime)
    a = sub.add_parser("allocator", help="template-bank time with vs without the malloc tuning (CPU)")
    a.add_argument("--unet", nargs="+", default=["configs/model/unet_cpu.yaml"])
    a.add_argument("--dtypes", nargs="+", default=["float32", "bfloat16"], choices=["float32", "bfloat16"])
    a.add_argument("--batch", type=int, default=25)
    a.add_argument("--chunk-size", type=int, default=1024)
    a.add_argument("--repeats", type=int, default=2)
    a.set_defaults(fn=allocator)
    g = sub.add_parser("render", help="images/s for rendering + writing")
    g.add_argument("--image-sizes", type=int, nargs="+", default=[128, 256])
    g.add_argument("--objects", type=int, default=20)
    g.add_argument("--workers", type=int, default=2)
    g.set_defaults(fn=render)
    args = p.parse_args(argv)
    return args.fn(args)
