"""``python -m nope_pl sweep occlusion|degradation --ckpt A [--ckpt B ...] --out DIR``.

``occlusion``: the paper's Table 2 (accuracy vs the share of the query covered).
``degradation``: one row per real-photo degradation of the query (JPEG, exposure, blur, noise,
resolution, framing, camera roll, mask fringe over clutter; :mod:`nope_pl.sweeps.degradation`).
``--ckpt`` takes checkpoint files or shipped models' names (``nope_general``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from nope_pl.retrieval.two_way import DEFAULT_MIRROR_PAIR, DEFAULT_TWO_WAY, check_two_way

__all__ = ["main"]


def _model_and_data_args(p: argparse.ArgumentParser, seed_help: str) -> None:
    """The options every sweep shares: the models, the evaluation data, where to write."""
    p.add_argument("--ckpt", action="append", required=True,
                   help="checkpoint or shipped model name (repeat for several models)")
    p.add_argument("--name", action="append", default=None, help="display name per --ckpt (default: class + file)")
    p.add_argument("--split", default="unseen", help="evaluation split (default: unseen)")
    p.add_argument("--data-root", default=None, help="dataset root (default: the checkpoint's)")
    p.add_argument("--seed", type=int, default=0, help=seed_help)
    p.add_argument("--batch-size", type=int, default=125, help="pairs per batch (multiple of 25)")
    p.add_argument("--template-level", type=int, default=None, help="NOPE template level (default: the model's test level)")
    p.add_argument("--two-way", type=int, default=None, metavar="K",
                   help="NOPE: re-score the forward top-K templates backwards (default: test's, "
                   f"two-way top-{DEFAULT_TWO_WAY}; 0: the forward ranking alone)")
    p.add_argument("--mirror-pair", action=argparse.BooleanOptionalAction, default=None,
                   help="NOPE: also read those templates on both images flipped left-right "
                   f"(default: test's, {'on' if DEFAULT_MIRROR_PAIR else 'off'})")
    p.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    p.add_argument("--out", required=True, help="output directory (an interrupted sweep keeps its "
                   "finished batches in OUT/partial/ and a re-run of the same command resumes there)")


def _parser() -> argparse.ArgumentParser:
    from nope_pl.sweeps.degradation import DEGRADATIONS, SIDES

    p = argparse.ArgumentParser(prog="python -m nope_pl sweep", description=__doc__)
    sub = p.add_subparsers(dest="sweep", required=True)
    o = sub.add_parser("occlusion", help="Table 2: accuracy vs Gaussian-noise occlusion of the query")
    _model_and_data_args(o, "occluder seed (same queries for every model)")
    o.add_argument("--ratios", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.15, 0.2, 0.25],
                   help="fractions of the object's bbox area covered (0..1)")
    d = sub.add_parser("degradation", help="accuracy per real-photo degradation of the query")
    _model_and_data_args(d, "seed of the random degradations")
    d.add_argument("--degradations", nargs="+", default=list(DEGRADATIONS), choices=list(DEGRADATIONS),
                   metavar="NAME", help=f"subset of: {', '.join(DEGRADATIONS)} (default: all)")
    d.add_argument("--side", choices=list(SIDES), default=SIDES[0],
                   help="the image of each pair that is degraded (default query; reference: a "
                   "user's imperfect reference photo, templates predicted from it)")
    d.add_argument("--exposure-tolerance", type=float, default=1.0, metavar="T",
                   help="--exposure-match leaves gains within [1/T, T] at 1 (default 1: corrects every difference)")
    d.add_argument("--exposure-match", action="store_true",
                   help="bring each degraded query to its reference's exposure first (pose --exposure-match)")
    return p


def _load_models(args) -> tuple[dict, dict]:
    """Every --ckpt read once (weights only), with its evaluation data serving pixels."""
    from nope_pl.inference.checkpoint import (
        eval_datamodule_for_checkpoint,
        load_pose_module,
        read_checkpoint,
    )

    if args.name is not None and len(args.name) != len(args.ckpt):
        raise SystemExit(f"--name given {len(args.name)} times for {len(args.ckpt)} --ckpt")
    models, datamodules = {}, {}
    for i, ckpt_path in enumerate(args.ckpt):
        ckpt = read_checkpoint(ckpt_path, "--ckpt")  # read once, weights only
        model = load_pose_module(ckpt)
        if args.template_level is not None and hasattr(model, "test_template_level"):
            model.test_template_level = args.template_level
        if args.two_way is not None and hasattr(model, "two_way"):
            try:
                model.two_way = check_two_way(args.two_way, "--two-way")
            except ValueError as e:
                raise SystemExit(str(e)) from None
        if args.mirror_pair is not None and hasattr(model, "mirror_pair"):
            model.mirror_pair = args.mirror_pair
        name = args.name[i] if args.name else f"{type(model).__name__.removesuffix('Module')} ({Path(ckpt_path).name})"
        models[name] = model
        datamodules[name] = eval_datamodule_for_checkpoint(
            model, ckpt, args.split, args.data_root, args.batch_size, args.device
        )
    return models, datamodules


def _evaluation(models: dict) -> dict:
    """How each model ranked (its :meth:`~nope_pl.lit.nope.NopeModule.evaluation_options`), for
    the sweep's json: every table says how it was made."""
    return {name: model.evaluation_options() for name, model in models.items()
            if hasattr(model, "evaluation_options")}


def _degradation(args) -> int:
    from nope_pl.atomic import atomic_write_json, atomic_write_text
    from nope_pl.reporting import table_to_csv, table_to_markdown
    from nope_pl.sweeps.degradation import DEGRADATIONS, evaluate_under_degradations
    from nope_pl.sweeps.perturb import SweepProgress
    from nope_pl.viz.sweep_plot import plot_degradation_sweep

    models, datamodules = _load_models(args)
    out = Path(args.out)
    progress = SweepProgress(out / "partial")
    results = {name: evaluate_under_degradations(model, datamodules[name], args.split,
                                                 args.degradations, args.seed, args.device,
                                                 exposure_match=args.exposure_match, side=args.side,
                                                 exposure_tolerance=args.exposure_tolerance,
                                                 progress=progress)
               for name, model in models.items()}
    header = ["degradation", "what it imitates"]
    for name in models:
        header += [f"{name} acc30", f"{name} median"]
    rows = []
    for deg in args.degradations:
        row = [deg, DEGRADATIONS[deg][0]]
        for name in models:
            mean = results[name][deg].category_mean[1]
            row += [mean.acc_pct[30.0], mean.median_deg]
        rows.append(row)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "degradation.json", {
        "split": args.split, "seed": args.seed, "checkpoints": args.ckpt,
        "exposure_match": args.exposure_match, "exposure_tolerance": args.exposure_tolerance,
        "side": args.side, "evaluation": _evaluation(models),
        "models": {name: {deg: {"acc30": r.category_mean[1].acc_pct[30.0],
                                "acc15": r.category_mean[1].acc_pct.get(15.0),
                                "median_deg": r.category_mean[1].median_deg}
                          for deg, r in by_deg.items()}
                   for name, by_deg in results.items()},
    })
    atomic_write_text(out / "degradation.csv", table_to_csv(header, rows))
    md = (f"## Degraded {'references' if args.side == 'reference' else 'queries'} ({args.split}, top-1, mean over categories)\n\n"
          f"Acc30 in %, median in degrees; "
          f"{'references degraded, queries clean' if args.side == 'reference' else 'references are clean'}"
          f"{'; queries matched to their reference exposure' if args.exposure_match else ''}.\n\n"
          f"{table_to_markdown(header, rows)}\n")
    atomic_write_text(out / "degradation.md", md)
    plot_degradation_sweep({name: {deg: r.category_mean[1].acc_pct[30.0] for deg, r in by.items()}
                            for name, by in results.items()}, out / "degradation.png")
    progress.clear()
    print("\n" + md)
    print(f"sweep written to {out}/degradation.json, degradation.csv, degradation.md, degradation.png")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.sweep == "degradation":
        return _degradation(args)
    from nope_pl.atomic import atomic_write_json, atomic_write_text
    from nope_pl.reporting import table_to_csv, table_to_markdown
    from nope_pl.sweeps.occlusion import PAPER_TABLE2, run_occlusion_sweep
    from nope_pl.sweeps.perturb import SweepProgress
    from nope_pl.viz.sweep_plot import plot_occlusion_sweep

    if any(not 0.0 <= r < 1.0 for r in args.ratios):
        raise SystemExit(f"--ratios must lie in [0, 1), got {args.ratios}")
    models, datamodules = _load_models(args)
    out = Path(args.out)
    progress = SweepProgress(out / "partial")
    result = run_occlusion_sweep(models, datamodules, args.split, args.ratios, args.seed, args.device,
                                 progress)
    out.mkdir(parents=True, exist_ok=True)
    header, rows = result.table()
    atomic_write_json(out / "occlusion.json", {**result.to_json(), "checkpoints": args.ckpt,
                                               "seed": args.seed, "paper": PAPER_TABLE2,
                                               "evaluation": _evaluation(models)})
    atomic_write_text(out / "occlusion.csv", table_to_csv(header, rows))
    md = (f"## Occlusion sweep ({args.split}, top-1, mean over categories)\n\n"
          f"Acc30 in %, median in degrees; ratio = share of the object's bbox covered.\n\n"
          f"{table_to_markdown(header, rows)}\n")
    atomic_write_text(out / "occlusion.md", md)
    plot_occlusion_sweep(result, out / "occlusion.png", paper=PAPER_TABLE2)
    progress.clear()
    print("\n" + md)
    print(f"sweep written to {out}/occlusion.json, occlusion.csv, occlusion.md, occlusion.png")
    return 0
