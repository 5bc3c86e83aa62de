"""``python -m nope_pl sweep occlusion --ckpt A.ckpt [--ckpt B.ckpt ...] --ratios ...``."""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m nope_pl sweep", description=__doc__)
    sub = p.add_subparsers(dest="sweep", required=True)
    o = sub.add_parser("occlusion", help="Table 2: accuracy vs Gaussian-noise occlusion of the query")
    o.add_argument("--ckpt", action="append", required=True, help="checkpoint (repeat for several models)")
    o.add_argument("--name", action="append", default=None, help="display name per --ckpt (default: class + file)")
    o.add_argument("--ratios", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.15, 0.2, 0.25],
                   help="fractions of the object's bbox area covered (0..1)")
    o.add_argument("--split", default="unseen", help="evaluation split (default: unseen)")
    o.add_argument("--data-root", default=None, help="dataset root (default: the checkpoint's)")
    o.add_argument("--seed", type=int, default=0, help="occluder seed (same queries for every model)")
    o.add_argument("--batch-size", type=int, default=125, help="pairs per batch (multiple of 25)")
    o.add_argument("--template-level", type=int, default=None, help="NOPE template level (default: the model's test level)")
    o.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    o.add_argument("--out", required=True, help="output directory")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from nope_pl.atomic import atomic_write_json, atomic_write_text
    from nope_pl.inference.checkpoint import (
        eval_datamodule_for_checkpoint,
        load_pose_estimator,
        read_checkpoint,
    )
    from nope_pl.reporting import table_to_csv, table_to_markdown
    from nope_pl.sweeps.occlusion import PAPER_TABLE2, run_occlusion_sweep
    from nope_pl.viz.sweep_plot import plot_occlusion_sweep

    if any(not 0.0 <= r < 1.0 for r in args.ratios):
        raise SystemExit(f"--ratios must lie in [0, 1), got {args.ratios}")
    if args.name is not None and len(args.name) != len(args.ckpt):
        raise SystemExit(f"--name given {len(args.name)} times for {len(args.ckpt)} --ckpt")
    models, datamodules = {}, {}
    for i, ckpt_path in enumerate(args.ckpt):
        ckpt = read_checkpoint(ckpt_path, "--ckpt")  # read once, weights only
        model = load_pose_estimator(ckpt)
        if args.template_level is not None and hasattr(model, "test_template_level"):
            model.test_template_level = args.template_level
        name = args.name[i] if args.name else f"{type(model).__name__.removesuffix('Module')} ({Path(ckpt_path).name})"
        models[name] = model
        datamodules[name] = eval_datamodule_for_checkpoint(
            model, ckpt, args.split, args.data_root, args.batch_size, args.device
        )
    result = run_occlusion_sweep(models, datamodules, args.split, args.ratios, args.seed, args.device)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    header, rows = result.table()
    atomic_write_json(out / "occlusion.json", {**result.to_json(), "checkpoints": args.ckpt,
                                               "seed": args.seed, "paper": PAPER_TABLE2})
    atomic_write_text(out / "occlusion.csv", table_to_csv(header, rows))
    md = (f"## Occlusion sweep ({args.split}, top-1, mean over categories)\n\n"
          f"Acc30 in %, median in degrees; ratio = share of the object's bbox covered.\n\n"
          f"{table_to_markdown(header, rows)}\n")
    atomic_write_text(out / "occlusion.md", md)
    plot_occlusion_sweep(result, out / "occlusion.png", paper=PAPER_TABLE2)
    print("\n" + md)
    print(f"sweep written to {out}/occlusion.json, occlusion.csv, occlusion.md, occlusion.png")
    return 0
