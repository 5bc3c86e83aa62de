"""``python -m nope_pl benchmark``: one table of ratios, each measured side by side in one run.

Rows (each a pair of variants timed on the same machine, same weights, interleaved A B B A ...
after a warm-up of both, so that a machine speeding up or slowing down biases neither):

- **template bank, batched vs a per-template loop**: the 337 templates of one reference in
  chunks of the U-Net, against one forward pass per template (how the public NOPE code predicts
  them), for the CPU U-Net and the paper U-Net, both in float32; and, where the device has
  native half precision, the CPU U-Net's batched bank in that precision (what ``pose`` runs by
  default there) against the same float32 loop;
- **two-way top-40 per query** (``pose --two-way 40``): the 40 backward U-Net passes one query
  adds, against the 337-template bank one reference costs (CPU U-Net, the bank's dtype here);
- **neighbour search per query**: one 4x32x32 query latent against 342 templates, against the
  paper's 0.18 s (one V100);
- **bank memory**: 342 templates of 4x32x32 latents in float32 and float16, against the
  paper's 22.4 MB;
- **training throughput** (pairs per second of the CPU U-Net at 64 px): cached latents vs
  encoding both images on the fly; channels_last on/off; bf16 autocast on/off;
  ``torch.compile`` on/off (not in ``--quick``).

``--quick`` (under a minute on 2 CPU cores) shrinks the repeats and the paper U-Net's template
count, which each row states. Figures are wall-clock medians; machines vary, so only the
ratios of one run compare, and the date, device and load are printed with them.
"""

from __future__ import annotations

import argparse
import copy
import datetime
import os
import platform
import statistics
from collections.abc import Callable
from pathlib import Path

import torch

from nope_pl.retrieval.bank import _precision_context
from nope_pl.runtime import bank_torch_dtype, native_bf16_cpu, preferred_bank_dtype

__all__ = ["PAPER", "main", "run_table"]

#: the paper's figures (one V100): neighbour search per query, bank memory
PAPER = {"neighbour_search_s": 0.18, "bank_memory_mb": 22.4}
ROOT = Path(__file__).parents[1]


def _median_s(fn: Callable[[], object], device: torch.device, repeats: int, warmup: int = 1) -> float:
    from nope_pl.retrieval.benchmark import _timed

    return _timed(fn, device, repeats, warmup)


def _side_by_side(
    fn_a: Callable[[], object], fn_b: Callable[[], object], device: torch.device, repeats: int,
    warmup: int = 1,
) -> tuple[float, float]:
    """Median seconds of ``fn_a`` and ``fn_b``, timed interleaved (A B B A A B ...) after
    ``warmup`` runs of each: a machine that speeds up or slows down during the benchmark
    (caches warming, another job) then biases neither side."""
    from nope_pl.retrieval.benchmark import _timed

    for _ in range(warmup):
        fn_a(), fn_b()
    times_a, times_b = [], []
    for i in range(repeats):
        order = ((fn_a, times_a), (fn_b, times_b))
        for fn, times in (order if i % 2 == 0 else order[::-1]):
            times.append(_timed(fn, device, 1, 0))
    return statistics.median(times_a), statistics.median(times_b)


def _unet(name: str, device: torch.device):
    from nope_pl.benchmarks import _unet_from_yaml

    unet, fields = _unet_from_yaml(ROOT / "configs" / "model" / f"unet_{name}.yaml")
    return unet.to(device).eval(), fields


def _row(name: str, a_label: str, a: float, b_label: str, b: float, unit: str, note: str = "",
         higher_is_better: bool = False) -> dict:
    """One row: variant A, variant B and how many times better A is than B."""
    ratio = (a / b) if higher_is_better else (b / a)
    return {"row": name, "a": a_label, "a_value": a, "b": b_label, "b_value": b, "unit": unit,
            "ratio": ratio, "note": note}


@torch.inference_mode()
def _bank_rows(device: torch.device, quick: bool, repeats: int) -> list[dict]:
    from nope_pl.geometry.rotations import rotation_6d_to_matrix
    from nope_pl.retrieval.bank import benchmark_templates

    gen = torch.Generator().manual_seed(0)
    R_ref = rotation_6d_to_matrix(torch.randn(1, 6, generator=gen))
    R_all = benchmark_templates(R_ref, level=2).R_templates[0]  # (337, 3, 3)
    return [row for name in ("cpu", "paper") for row in _bank_row(name, R_all, gen, device, quick, repeats)]


def _bank_row(name: str, R_all, gen, device: torch.device, quick: bool, repeats: int) -> list[dict]:
    unet, fields = _unet(name, device)
    shape = (fields["latent_channels"], fields["latent_size"], fields["latent_size"])
    # the paper U-Net is ~180x the CPU one: on a CPU it runs on fewer templates
    n = len(R_all) if name == "cpu" or device.type == "cuda" else (8 if quick else 32)
    R = R_all[:n].to(device)
    ref = torch.randn(1, *shape, generator=gen).to(device)
    chunk = 337 if device.type == "cuda" or name == "cpu" else 8

    def batched():
        for start in range(0, n, chunk):
            stop = min(n, start + chunk)
            unet(ref.expand(stop - start, *shape), R[start:stop])

    def loop():
        for i in range(n):
            unet(ref, R[i : i + 1])

    reps = 1 if name == "paper" and device.type == "cpu" else repeats
    t_batched, t_loop = _side_by_side(batched, loop, device, reps)
    note = f"{n} templates" + ("" if n == len(R_all) else f" of {len(R_all)} (paper U-Net on a CPU)")
    rows = [_row(f"template bank, unet_{name}", "batched", t_batched,
                 "per-template loop (public NOPE code)", t_loop, "s", note)]
    dtype = preferred_bank_dtype(device)
    if name == "cpu" and dtype != "float32":  # what `pose` runs here: the batched bank in half precision

        def batched_half():
            with _precision_context(device, getattr(torch, dtype)):
                batched()

        t_half, t_loop = _side_by_side(batched_half, loop, device, reps)
        rows.append(_row(f"template bank, unet_{name}", f"batched {dtype} (pose's default here)",
                         t_half, "per-template loop float32", t_loop, "s", note))
    return rows


@torch.inference_mode()
def _two_way_rows(device: torch.device, repeats: int, k: int | None = None) -> list[dict]:
    """What two-way scoring adds per query (``k`` backward passes; default ``pose``'s,
    :data:`~nope_pl.retrieval.two_way.DEFAULT_TWO_WAY`), and the mirrored pair's readings on top
    (``mirror_pair``: 2 ``k`` passes), beside the reference's bank."""
    from nope_pl.geometry.rotations import rotation_6d_to_matrix
    from nope_pl.retrieval.bank import benchmark_templates, build_template_bank
    from nope_pl.retrieval.two_way import DEFAULT_TWO_WAY, backward_distances, mirrored_distances

    k = DEFAULT_TWO_WAY if k is None else k

    unet, fields = _unet("cpu", device)
    shape = (fields["latent_channels"], fields["latent_size"], fields["latent_size"])
    gen = torch.Generator().manual_seed(2)
    R_ref = rotation_6d_to_matrix(torch.randn(1, 6, generator=gen))
    R_all = benchmark_templates(R_ref, level=2).R_templates.to(device)  # (1, 337, 3, 3)
    ref, query = (torch.randn(1, *shape, generator=gen).to(device) for _ in range(2))
    dtype_name = preferred_bank_dtype(device)
    dtype = bank_torch_dtype(dtype_name)

    def two_way():
        backward_distances(unet, ref, query, R_all[:, :k], dtype=dtype)

    def bank():
        build_template_bank(unet, ref, R_all, dtype=dtype)

    def mirror_pair():
        mirrored_distances(unet, ref, query, R_all[:, :k], dtype=dtype)  # the flipped latents' stand-ins

    t_two_way, t_bank = _side_by_side(two_way, bank, device, repeats)
    t_mirror, t_bank_again = _side_by_side(mirror_pair, bank, device, repeats)
    return [_row(f"two-way top-{k} per query, unet_cpu", f"{k} backward passes", t_two_way,
                 f"the bank of one reference ({R_all.shape[1]} templates)", t_bank, "s", dtype_name),
            _row(f"mirrored pair, top-{k} per query, unet_cpu", f"{2 * k} passes (mirror_pair)", t_mirror,
                 f"the bank of one reference ({R_all.shape[1]} templates)", t_bank_again, "s", dtype_name)]


@torch.inference_mode()
def _search_and_memory_rows(device: torch.device, repeats: int) -> list[dict]:
    from nope_pl.retrieval.matching import squared_l2_distances

    gen = torch.Generator().manual_seed(1)
    bank = torch.randn(1, 342, 4, 32, 32, generator=gen).to(device)
    query = torch.randn(1, 4, 32, 32, generator=gen).to(device)
    t = _median_s(lambda: squared_l2_distances(query, bank), device, max(5, repeats * 5))
    fp32_mb = bank.numel() * 4 / 1e6
    fp16_mb = bank.numel() * 2 / 1e6
    return [
        _row("neighbour search per query (342 x 4x32x32)", "this project", t,
             "paper (V100)", PAPER["neighbour_search_s"], "s"),
        _row("bank memory fp32 (342 x 4x32x32)", "this project", fp32_mb, "paper", PAPER["bank_memory_mb"], "MB"),
        _row("bank memory fp16 (342 x 4x32x32)", "this project", fp16_mb, "paper", PAPER["bank_memory_mb"], "MB"),
    ]


def _training_rows(device: torch.device, quick: bool, repeats: int) -> list[dict]:
    """Pairs per second of one training step of the CPU U-Net (batch 32, 64 px / 16x16)."""
    from nope_pl.models.encoder import FrozenEncoder

    torch.manual_seed(0)
    batch, steps = 32, (2 if quick else 5)
    unet, fields = _unet("cpu", device)
    unet.train()
    encoder = FrozenEncoder("embedded").to(device)
    images = torch.rand(2, batch, 3, 64, 64, device=device)
    latents = torch.randn(2, batch, 4, 16, 16, device=device)
    R = torch.linalg.qr(torch.randn(batch, 3, 3, device=device))[0]
    R = R * torch.det(R).sign()[:, None, None]

    def variant(model, encode: bool = False, bf16: bool = False, channels_last: bool = False):
        """``steps`` training steps of one variant (its own optimizer)."""
        optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4)
        fmt = torch.channels_last if channels_last else torch.contiguous_format

        def step():
            if encode:
                with torch.no_grad():
                    ref, query = encoder.encode(images[0]), encoder.encode(images[1])
            else:
                ref, query = latents[0], latents[1]
            ref = ref.contiguous(memory_format=fmt)
            with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
                loss = torch.nn.functional.mse_loss(model(ref, R).float(), query)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()

        def steps_fn():
            for _ in range(steps):
                step()

        return steps_fn

    def compare(a_label: str, a, b_label: str, b, note: str = "") -> dict:
        t_a, t_b = _side_by_side(a, b, device, repeats)
        return _row(row, a_label, batch * steps / t_a, b_label, batch * steps / t_b, "pairs/s",
                    note, higher_is_better=True)

    eager = variant(unet)
    for _ in range(3 if quick else 10):  # the first steps of a process are slow (allocator, kernels)
        eager()
    row = "training pairs/s, CPU U-Net"
    rows = [compare("cached latents", eager, "encoding on the fly", variant(unet, encode=True))]
    unet_cl = copy.deepcopy(unet).to(memory_format=torch.channels_last)
    rows.append(compare("channels_last", variant(unet_cl, channels_last=True), "contiguous", eager))
    rows.append(compare("bf16 autocast", variant(unet, bf16=True), "float32", eager,
                        "native bf16 on this CPU" if native_bf16_cpu() else "no native bf16 here"))
    if quick:
        rows.append({"row": row, "a": "torch.compile", "a_value": None,
                     "b": "eager", "b_value": None, "unit": "pairs/s", "ratio": None,
                     "note": "not run with --quick (compilation takes minutes on a CPU)"})
    else:
        try:
            compiled = variant(torch.compile(copy.deepcopy(unet)))
            compiled()  # compile outside the timing
            rows.append(compare("torch.compile", compiled, "eager", eager))
        except Exception as e:  # no compiler toolchain: say so in the table
            rows.append({"row": row, "a": "torch.compile", "a_value": None,
                         "b": "eager", "b_value": None, "unit": "pairs/s", "ratio": None,
                         "note": f"torch.compile failed here: {type(e).__name__}"})
    return rows


def run_table(device: str = "cpu", quick: bool = False) -> dict:
    dev = torch.device(device)
    repeats = 1 if quick else 5
    rows = (_bank_rows(dev, quick, repeats) + _two_way_rows(dev, repeats) + _search_and_memory_rows(dev, repeats)
            + _training_rows(dev, quick, repeats))
    name = torch.cuda.get_device_name(dev) if dev.type == "cuda" else (platform.processor() or platform.machine())
    return {
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "device": f"{dev.type}: {name}, {os.cpu_count()} CPU cores",
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "torch": torch.__version__, "threads": torch.get_num_threads(), "quick": quick,
        "rows": rows,
    }


def _fmt(value, unit: str) -> str:
    if value is None:
        return "-"
    if unit == "s":
        return f"{value:.4f} s" if value < 0.1 else f"{value:.3f} s"
    return f"{value:.1f} {unit}"


def to_markdown(table: dict) -> str:
    lines = [f"Measured {table['date']} on {table['device']} (load average "
             f"{', '.join(f'{x:.2f}' for x in table['load_average'] or ())}), torch {table['torch']}, "
             f"{table['threads']} threads{', --quick' if table['quick'] else ''}.", "",
             "| row | A | A | B | B | A vs B | note |", "|---|---|---|---|---|---|---|"]
    for r in table["rows"]:
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.1f}x"
        lines.append(f"| {r['row']} | {r['a']} | {_fmt(r['a_value'], r['unit'])} | {r['b']} | "
                     f"{_fmt(r['b_value'], r['unit'])} | {ratio} | {r['note']} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m nope_pl benchmark", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    p.add_argument("--quick", action="store_true", help="under a minute on 2 CPU cores")
    p.add_argument("--out", default=None, help="also write the table as JSON (and .md beside it)")
    args = p.parse_args(argv)
    table = run_table(args.device, args.quick)
    md = to_markdown(table)
    print(md)
    for r in table["rows"]:
        if r["row"].startswith("template bank"):
            print(f"{r['row']}: {r['a']} is {r['ratio']:.1f}x faster than the {r['b']} "
                  f"({r['note']})")
    if args.out:
        from nope_pl.atomic import atomic_write_json, atomic_write_text

        atomic_write_json(Path(args.out), table)
        atomic_write_text(Path(args.out).with_suffix(".md"), md)
        print(f"written to {args.out}")
    return 0
