"""``python -m nope_pl bop``: BOP-format data.

- ``bop render --out DIR``: the project's own cluttered BOP test set (:mod:`nope_pl.bop.scenes`),
  resumable; read back by :class:`~nope_pl.bop.dataset.BopDataset` like a downloaded T-LESS.

- ``bop eval --dataset DIR --out DIR``: NOPE (one rendered reference per object), CAD templates
  and the reference-rotation prior on its targets, translation from the ground truth and from
  the box; BOP results CSVs and ``results.json`` / ``results.md`` (:mod:`nope_pl.bop.evaluate`).
"""

from __future__ import annotations

import argparse
import sys

from nope_pl.retrieval.two_way import DEFAULT_MIRROR_PAIR, DEFAULT_TWO_WAY

__all__ = ["main"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m nope_pl bop", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render the cluttered synthetic BOP test set")
    r.add_argument("--out", required=True, help="dataset folder (resumes when it exists)")
    r.add_argument("--scenes", type=int, default=10)
    r.add_argument("--images-per-scene", type=int, default=8)
    r.add_argument("--objects-per-scene", type=int, default=6)
    r.add_argument("--image-size", type=int, default=256)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--categories", default=None,
                   help="comma-separated categories, one object each (default: the 10 unseen ones)")
    r.add_argument("--no-progress", action="store_true")

    e = sub.add_parser("eval", help="NOPE / CAD templates on a BOP dataset, BOP errors (VSD, MSSD, MSPD)")
    e.add_argument("--dataset", required=True, help="BOP dataset folder (models/, <split>/)")
    e.add_argument("--split", default="test", help="e.g. test, test_primesense (T-LESS)")
    e.add_argument("--targets", default=None, help="BOP targets file (default DATASET/test_targets_bop19.json "
                   "when it exists, else every annotated instance)")
    e.add_argument("--out", required=True, help="folder for the BOP CSVs and the tables")
    e.add_argument("--ckpt", default="nope_protocol", help="NOPE checkpoint or shipped model (its encoder "
                   "also encodes the CAD templates); default nope_protocol")
    e.add_argument("--modes", default="nope,cad,prior", help="comma-separated: nope, cad, prior")
    e.add_argument("--obj-ids", default=None, help="e.g. 19-30 (T-LESS, the paper) or 1,5,7")
    e.add_argument("--detections", default=None, help="BOP detections JSON (scene_id, image_id, category_id, "
                   "bbox, score): crop from these boxes instead of the ground truth's")
    e.add_argument("--min-visib-fract", type=float, default=0.1)
    e.add_argument("--max-targets", type=int, default=None)
    e.add_argument("--query-mask", choices=("box", "visib"), default="box",
                   help="crop with the box only (the paper) or the ground-truth visible mask")
    e.add_argument("--ref-elevation-deg", type=float, default=30.0,
                   help="elevation of the rendered reference view of each object")
    e.add_argument("--template-level", type=int, default=2)
    e.add_argument("--two-way", type=int, default=None, metavar="K",
                   help=f"NOPE: re-score the forward top-K templates backwards (default: pose's, {DEFAULT_TWO_WAY}; "
                   "0: the forward ranking alone); results.json records it under options")
    e.add_argument("--mirror-pair", action=argparse.BooleanOptionalAction, default=None,
                   help="NOPE: also read those templates on both images flipped left-right "
                   f"(default: pose's, {'on' if DEFAULT_MIRROR_PAIR else 'off'})")
    e.add_argument("--device", default="cpu")
    e.add_argument("--no-progress", action="store_true")
    return p


def _obj_ids(text: str | None) -> list[int] | None:
    if not text:
        return None
    ids: list[int] = []
    try:
        for part in text.split(","):
            lo, _, hi = part.partition("-")
            ids += list(range(int(lo), int(hi) + 1)) if hi else [int(lo)]
    except ValueError:
        raise ValueError(f"--obj-ids {text!r}: numbers or ranges, e.g. 19-30 or 1,5,7") from None
    return ids


def _eval(args) -> int:
    from pathlib import Path

    from nope_pl.bop.dataset import BopDataset
    from nope_pl.bop.evaluate import BopEvalOptions, evaluate_bop

    options = BopEvalOptions(
        ckpt=args.ckpt, modes=tuple(m.strip() for m in args.modes.split(",") if m.strip()),
        min_visib_fract=args.min_visib_fract, obj_ids=_obj_ids(args.obj_ids), max_targets=args.max_targets,
        query_mask=args.query_mask, ref_elevation_deg=args.ref_elevation_deg,
        template_level=args.template_level, device=args.device, detections=args.detections,
        **({} if args.two_way is None else {"two_way": args.two_way}),
        **({} if args.mirror_pair is None else {"mirror_pair": args.mirror_pair}),
    )
    dataset = BopDataset(args.dataset, args.split)
    targets = args.targets
    if targets is None and (Path(args.dataset) / "test_targets_bop19.json").is_file():
        targets = Path(args.dataset) / "test_targets_bop19.json"
    evaluate_bop(dataset, args.out, options, targets, progress=not args.no_progress)
    print((Path(args.out) / "results.md").read_text())
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    from nope_pl.errors import NopeError

    try:
        if args.command == "eval":
            return _eval(args)
        from nope_pl.bop.scenes import BopSceneSpec, write_bop_scenes

        spec = BopSceneSpec(
            scenes=args.scenes, images_per_scene=args.images_per_scene,
            objects_per_scene=args.objects_per_scene, image_size=args.image_size, seed=args.seed,
            categories=args.categories.split(",") if args.categories else None,
        )
        out = write_bop_scenes(args.out, spec, progress=not args.no_progress)
    except (ValueError, NopeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"BOP dataset -> {out} (models/, test/, test_targets_bop19.json)")
    return 0
