"""``python -m nope_pl pose``: the command line of :mod:`nope_pl.inference.session`.

Flags are parsed into a :class:`~nope_pl.inference.session.PoseOptions` and the pairs into
:class:`~nope_pl.inference.inputs.PairSpec` s; a :class:`~nope_pl.inference.session.PoseSession`
does the work. This module owns only the parser, the mapping of parameters to flags in
messages (:data:`FLAGS`), the batch summary (``summary.csv``) and what is printed. See
docs/pose.md for usage and the ``pose.json`` schema.
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from pathlib import Path

from nope_pl.atomic import atomic_path
from nope_pl.errors import NopeError
from nope_pl.inference.images import DEFAULT_MARGIN, InputError
from nope_pl.inference.inputs import PAIR_COLUMNS, PairSpec, RecordViews, read_pairs
from nope_pl.inference.nope import NOTHING_KNOWN_SETTING, QUERY_ELEVATION_CHOICES
from nope_pl.inference.session import TEMPLATE_CHOICES, PoseOptions, PoseSession, option_names
from nope_pl.retrieval.two_way import DEFAULT_MIRROR_PAIR, DEFAULT_TWO_WAY
from nope_pl.runtime import BANK_DTYPES

__all__ = ["FLAGS", "build_parser", "main", "options_from_args"]

#: parameter (of PoseOptions, PairSpec, the readers) -> its flag, for messages
FLAGS = {
    name: "--" + name.replace("_", "-")
    for name in (*option_names(), "ref", "query", "ref_mask", "query_mask", "ref_bbox",
                 "query_bbox", "ref_elevation_deg", "ref_pose", "query_pose", "pairs",
                 "query_dir", "query_video")
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m nope_pl pose",
        description=(
            "Estimate the rotation reference camera -> query camera (R_query_ref) of an object "
            "from one reference image, with NOPE (--ckpt) or with CAD templates (--cad-mesh)."
        ),
        epilog="Details and the pose.json schema: docs/pose.md",
    )
    g = p.add_argument_group("inputs (RGBA, image + mask, or image + box)")
    g.add_argument("--ref", help="reference image")
    g.add_argument("--query", help="query image")
    g.add_argument("--ref-mask", help="reference mask (non-zero = object)")
    g.add_argument("--query-mask", help="query mask")
    g.add_argument("--ref-bbox", help="reference object box x_min,y_min,x_max,y_max (pixels)")
    g.add_argument("--query-dir", metavar="DIR",
                   help="many queries: every image of DIR (name order) against one --ref; the "
                   "bank is built once (frames.csv/.jsonl, rotation.png)")
    g.add_argument("--query-video", metavar="FILE",
                   help="many queries: every frame of a video file (OpenCV) against one --ref")
    g.add_argument("--every", type=int, default=1, metavar="N",
                   help="--query-dir/--query-video: take every N-th frame (default 1)")
    g.add_argument("--max-frames", type=int, default=None, metavar="N",
                   help="--query-dir/--query-video: stop after N frames")
    g.add_argument("--query-bbox", help="query object box x_min,y_min,x_max,y_max")
    g.add_argument(
        "--pairs",
        help="batch mode: CSV with columns "
        + ",".join(PAIR_COLUMNS)
        + " (query required, ref required with --ckpt; paths relative to the CSV)",
    )
    g.add_argument("--out", required=True, help="output folder")

    g = p.add_argument_group("model")
    g.add_argument(
        "--ckpt",
        help="NOPE checkpoint (python -m nope_pl fit) or a shipped model's name: nope_general "
        "(the default: trained for users on all categories) or nope_protocol (the Table 1 "
        "model, trained on the paper's 13 training categories only)",
    )
    g.add_argument(
        "--image-size",
        type=int,
        help="model input size (default: from the checkpoint; 64 in CAD mode)",
    )
    g.add_argument(
        "--encoder",
        help="encoder: 'embedded', a diffusers VAE folder, or (CAD mode) "
        "'pixels' (downsampled pixels, a baseline); default: the checkpoint's",
    )
    g.add_argument("--device", default="cpu", help="torch device (default cpu)")

    g = p.add_argument_group("what is known about the poses")
    g.add_argument(
        "--ref-elevation-deg",
        type=float,
        help="elevation of the reference camera above the object's horizontal plane: "
        "templates on the upper hemisphere instead of the full sphere",
    )
    g.add_argument(
        "--ref-pose",
        help="reference pose file (.npy/.txt/.json): 4x4 T_cam_obj or "
        "3x3 R (OpenCV camera) -> benchmark templates",
    )
    g.add_argument("--query-pose", help="true query pose file, to report the error")
    g.add_argument(
        "--record",
        metavar="SPLIT_DIR:IDX",
        help="a dataset object (docs/dataset_format.md): its mesh, symmetry and view "
        "poses; --ref/--query default to its views",
    )
    g.add_argument("--ref-view", type=int, default=0, help="with --record: reference view 0-4")
    g.add_argument("--query-view", type=int, default=0, help="with --record: query view 0-4")

    g = p.add_argument_group("CAD templates and visual check")
    g.add_argument(
        "--cad-mesh",
        metavar="MESH",
        help="CAD-template mode: templates are encoded renders of this mesh; "
        "outputs the query's absolute rotation R_query",
    )
    g.add_argument(
        "--cad", action="store_true", help="CAD-template mode with the mesh of --mesh or --record"
    )
    g.add_argument("--mesh", help="the object's mesh, for check.png (render at the prediction)")
    g.add_argument(
        "--up-axis",
        choices=("z", "y", "x"),
        default="z",
        help="axis pointing up in the mesh file (y for ShapeNet; default z)",
    )
    g.add_argument(
        "--hemisphere",
        choices=("upper", "full"),
        default="upper",
        help="CAD template cameras (default upper, like the benchmark)",
    )

    g = p.add_argument_group("matching")
    g.add_argument(
        "--templates",
        default="auto",
        choices=TEMPLATE_CHOICES,
        help="NOPE template placement (auto: benchmark when the reference pose is known, "
        "reference_frame_hint when --ref-elevation-deg is given, else the elevation estimated "
        f"from the reference image ({NOTHING_KNOWN_SETTING}; pose.json gives the estimate and "
        "its uncertainty), or reference_frame without an elevation head. With nothing known: "
        "reference_frame_marginal places the hint templates at three elevations spanning the "
        "estimate's uncertainty, scored jointly (3 banks), reference_frame_estimated at the "
        "estimate's mean only (one bank: about half the time))",
    )
    g.add_argument(
        "--elevation-head",
        default="auto",
        metavar="NAME|FILE|none",
        help="reference-elevation estimator (default auto: the shipped head made for the "
        "model's encoder; none: full-sphere templates when nothing is known)",
    )
    g.add_argument(
        "--bank-dtype",
        default="auto",
        choices=["auto", *BANK_DTYPES],
        help="precision of the predicted templates (default auto: bfloat16 where the CPU or GPU "
        "computes it natively, else float32; pose.json records which)",
    )
    g.add_argument("--template-level", "--level", dest="template_level", type=int, default=2,
                   help="icosphere level of the templates, 0-4 (default 2: 337 upper-hemisphere / 642 "
                   "full-sphere viewpoints, ~8 degrees apart; the configs' test_template_level; "
                   "--level is its old name)")
    g.add_argument("--topk", type=int, default=5, help="candidates reported")
    g.add_argument(
        "--temperature",
        default=None,
        help="softmax temperature (float or 'auto'; default: the model's)",
    )
    g.add_argument(
        "--margin",
        type=float,
        default=DEFAULT_MARGIN,
        help=f"crop margin per side, fraction of the box's longer side (default {DEFAULT_MARGIN})",
    )
    g.add_argument(
        "--exposure-match",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="bring the query's object to the reference's median brightness before matching "
        "(photos taken at different exposures); pose.json records the gain as exposure_gain",
    )
    g.add_argument(
        "--query-elevation",
        default="auto",
        choices=list(QUERY_ELEVATION_CHOICES),
        help="weigh the templates by the query's elevation, estimated by the same head as the "
        "reference's (default auto: whenever the reference elevation is estimated or given "
        "with --ref-elevation-deg; off: never); pose.json records it as query_elevation",
    )
    g.add_argument(
        "--two-way",
        type=int,
        default=DEFAULT_TWO_WAY,
        metavar="K",
        help="re-score the K best templates by the reference predicted back from the query "
        f"(K more U-Net passes per query; default {DEFAULT_TWO_WAY}; 0: off, the forward ranking "
        "alone); pose.json records it as two_way",
    )
    g.add_argument(
        "--mirror-pair",
        action=argparse.BooleanOptionalAction,
        default=DEFAULT_MIRROR_PAIR,
        help="also read those K templates on both images flipped left-right, forward and "
        f"backward (2 K more U-Net passes per query; default {'on' if DEFAULT_MIRROR_PAIR else 'off'}; "
        "--no-mirror-pair: two-way alone); pose.json records it as mirror_pair",
    )
    g.add_argument(
        "--no-crop",
        action="store_true",
        help="use whole images (padded to a square) instead of a crop around the object: for "
        "images already framed like the dataset renders (the test protocol's inputs)",
    )
    g.add_argument("--no-figure", action="store_true", help="write pose.json only")
    return p


def options_from_args(args: argparse.Namespace) -> PoseOptions:
    """The session options of parsed flags (``--no-crop``: no margin, ``--no-figure``)."""
    values = {name: getattr(args, name) for name in option_names() if hasattr(args, name)}
    values["margin"] = None if args.no_crop else args.margin
    values["figures"] = not args.no_figure
    return PoseOptions(**values)


def _single_pair(args, record: RecordViews | None) -> PairSpec:
    ref, query = args.ref, args.query
    if record is not None:
        for flag, v in (("--ref-view", args.ref_view), ("--query-view", args.query_view)):
            if not 0 <= v < 5:
                raise InputError(f"{flag} {v}: views are numbered 0-4")
        if ref is None:
            ref = str(record.view_paths[args.ref_view])
        if query is None:
            query = str(record.view_paths[5 + args.query_view])
    if query is None:
        raise InputError("--query is required (or --pairs CSV, or --record)")
    return PairSpec(
        id="",
        ref=ref,
        query=query,
        ref_mask=args.ref_mask,
        query_mask=args.query_mask,
        ref_bbox=args.ref_bbox,
        query_bbox=args.query_bbox,
        ref_elevation_deg=args.ref_elevation_deg,
        ref_pose=args.ref_pose,
        query_pose=args.query_pose,
    )


def _summary_row(pair: PairSpec, record: dict | None, error: str | None) -> dict:
    row = {
        "id": pair.id,
        "ref": pair.ref or "",
        "query": pair.query,
        "status": "ok" if error is None else "error",
    }
    if record is not None:
        R = record["R_query_ref"] if record["R_query_ref"] is not None else record["R_query"]
        row.update(
            score=f"{record['score']:.6f}",
            confidence="" if record["confidence"] is None else f"{record['confidence']:.6f}",
            num_modes=record["ambiguity"]["num_modes"],
            is_ambiguous=record["ambiguity"]["is_ambiguous"],
            error_deg=f"{record['ground_truth']['error_deg']:.3f}"
            if "ground_truth" in record
            else "",
            rotation=" ".join(f"{x:.6f}" for r in R for x in r),
        )
    row["message"] = error or ""
    return row


#: options whose values may start with "-" (boxes with negative coordinates, elevations)
_VALUE_MAY_BE_NEGATIVE = ("--ref-bbox", "--query-bbox", "--ref-elevation-deg")


def _attach_negative_values(argv: list[str]) -> list[str]:
    """``--query-bbox -5,0,70,64`` -> ``--query-bbox=-5,0,70,64``: argparse would otherwise read
    a value starting with ``-`` as an option and reject the command."""
    out, i = [], 0
    while i < len(argv):
        arg = argv[i]
        if arg in _VALUE_MAY_BE_NEGATIVE and i + 1 < len(argv) and re.match(r"-[\d.]", argv[i + 1]):
            out.append(f"{arg}={argv[i + 1]}")
            i += 2
            continue
        out.append(arg)
        i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(_attach_negative_values(argv))
    try:
        options = options_from_args(args).check(FLAGS)
    except InputError as e:  # an option out of range: argparse's usage + error line
        parser.error(str(e))
    if args.ref_elevation_deg is not None and not -90 <= args.ref_elevation_deg <= 90:
        parser.error(f"--ref-elevation-deg {args.ref_elevation_deg}: must be in [-90, 90]")
    try:
        return _run(args, options)
    except NopeError as e:  # bad input, checkpoint or dataset: one line naming it
        print(f"error: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:  # no offscreen OpenGL: say how to install it, no traceback
        from nope_pl.render import EGLUnavailableError

        if not isinstance(e, EGLUnavailableError):
            raise
        print(f"error: rendering (CAD templates, check.png) is unavailable: {e}", file=sys.stderr)
        return 2


SUMMARY_COLUMNS = (
    "id", "ref", "query", "status", "score", "confidence", "num_modes", "is_ambiguous", "error_deg",
    "rotation", "message",
)  # fmt: skip


def _run(args: argparse.Namespace, options: PoseOptions) -> int:
    if args.pairs and (args.ref or args.query):
        raise InputError("--pairs replaces --ref/--query: give one or the other")
    sequence = args.query_dir or args.query_video
    if sequence and (args.query or args.pairs):
        raise InputError("--query-dir/--query-video replace --query and --pairs: give one of them")
    if args.query_dir and args.query_video:
        raise InputError("give one of --query-dir or --query-video")
    out = Path(args.out)
    session = PoseSession(options, FLAGS)
    if sequence:
        return _run_sequence(args, session, out)
    if not args.pairs:
        record = session.run(_single_pair(args, session.record), out)
        _print_result(record, out)
        return 0
    pairs = read_pairs(args.pairs, FLAGS["pairs"])
    rows, failed = [], 0
    for pair in pairs:
        try:
            rows.append(_summary_row(pair, session.run(pair, out / pair.id), None))
        except NopeError as e:  # report the row and go on with the others
            failed += 1
            print(f"error: {e}", file=sys.stderr)
            rows.append(_summary_row(pair, None, str(e)))
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "summary.csv") as tmp, tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=SUMMARY_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    print(f"{len(pairs) - failed}/{len(pairs)} pairs done -> {out / 'summary.csv'}")
    return 1 if failed else 0


def _run_sequence(args: argparse.Namespace, session: PoseSession, out: Path) -> int:
    """One reference, every frame of a folder or video: the bank once, one record per frame."""
    from nope_pl.inference.sequence import iter_frames, write_sequence

    pair = _single_pair(argparse.Namespace(**{**vars(args), "query": args.ref}), session.record)
    frames = iter_frames(args.query_dir, args.query_video, args.every, args.max_frames)
    result, bank = session.track(pair, frames, query_bbox=args.query_bbox)
    write_sequence(result, out, bank.ref_elevation)
    print(f"{len(result.records)} frames: bank {result.bank_s:.2f} s once, then {result.fps:.1f} frames/s "
          f"({bank.template_setting} templates) -> {out / 'frames.csv'}, {out / 'rotation.png'}")
    return 0


def _print_result(record: dict, out: Path) -> None:
    name, R = ("R_query_ref", record["R_query_ref"])
    if R is None:
        name, R = "R_query", record["R_query"]
    amb = record["ambiguity"]
    print(f"{name} (top-1, p = {record['score']:.3f}):")
    for row in R:
        print("  " + "  ".join(f"{x:+.4f}" for x in row))
    print(
        f"modes: {amb['num_modes']}{' (ambiguous)' if amb['is_ambiguous'] else ''}, "
        f"normalised entropy {amb['normalized_entropy']:.2f}"
    )
    if "ground_truth" in record:
        print(f"error vs ground truth: {record['ground_truth']['error_deg']:.1f} deg")
    print(f"-> {out / 'pose.json'}")
