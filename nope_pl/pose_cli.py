"""``python -m nope_pl pose``: the relative pose of your own reference / query images.

File I/O only: arguments, files and records are turned into prepared images, poses and meshes,
handed to :mod:`nope_pl.inference`, and the results written as ``pose.json`` / ``pose.png`` /
``check.png``. See docs/pose.md for usage and the ``pose.json`` schema.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from nope_pl.atomic import atomic_path, atomic_write_json
from nope_pl.errors import NopeError
from nope_pl.geometry import Symmetry, pose_problem
from nope_pl.inference.images import (
    DEFAULT_MARGIN,
    InputError,
    InputWarning,
    PreparedImage,
    load_image,
)
from nope_pl.retrieval import resolve_template_setting

__all__ = ["build_parser", "main"]

#: Columns of the batch CSV (``--pairs``); ``ref`` and ``query`` are paths, ``id`` names the
#: output folder. Relative paths are relative to the CSV file.
PAIR_COLUMNS = (
    "id", "ref", "query", "ref_mask", "query_mask", "ref_bbox", "query_bbox",
    "ref_elevation_deg", "ref_pose", "query_pose",
)  # fmt: skip
#: Input size of the embedded encoder, used in CAD mode when nothing else says it.
EMBEDDED_IMAGE_SIZE = 64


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
        choices=("auto", "benchmark", "reference_frame", "reference_frame_hint"),
        help="NOPE template placement (auto: benchmark when the reference pose is known, "
        "reference_frame_hint when --ref-elevation-deg is given, else the hint templates at the "
        "elevation estimated from the reference image (reference_frame_estimated; pose.json "
        "gives the estimate and its uncertainty), or reference_frame without an elevation head)",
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
        choices=["auto", "float32", "bfloat16", "float16"],
        help="precision of the predicted templates (default auto: bfloat16 where the CPU or GPU "
        "computes it natively, else float32; pose.json records which)",
    )
    g.add_argument("--level", type=int, default=2, help="icosphere level of the templates")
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
        "--no-crop",
        action="store_true",
        help="use whole images (padded to a square) instead of a crop around the object: for "
        "images already framed like the dataset renders (the test protocol's inputs)",
    )
    g.add_argument("--no-figure", action="store_true", help="write pose.json only")
    return p


# ------------------------------------------------------------------------------ inputs


def read_pose_file(path: str | Path, name: str) -> torch.Tensor:
    """(3, 3) rotation object -> camera from a .npy / .txt / .json file (4x4 or 3x3).

    JSON: a nested list, or an object with one of the keys ``T_cam_obj``, ``R_cam_obj``, ``R``.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{name} {path}: file not found")
    try:
        if path.suffix == ".npy":
            M = np.load(path)
        elif path.suffix == ".json":
            data = json.loads(path.read_text())
            if isinstance(data, dict):
                key = next((k for k in ("T_cam_obj", "R_cam_obj", "R") if k in data), None)
                if key is None:
                    raise ValueError("expected a key T_cam_obj, R_cam_obj or R")
                data = data[key]
            M = np.asarray(data, dtype=np.float64)
        else:
            M = np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None)
    except (OSError, ValueError) as e:
        raise InputError(f"{name} {path}: not a readable pose ({e})") from e
    M = np.asarray(M, dtype=np.float64)
    problem = pose_problem(M)  # the same rule as the dataset reader's
    if problem is not None:
        raise InputError(f"{name} {path}: {problem}")
    return torch.as_tensor(M[:3, :3], dtype=torch.float64).float()


@dataclass
class RecordViews:
    """A dataset object given by ``--record SPLIT_DIR:IDX``."""

    spec: str
    record: object  # nope_pl.data.dataset.ObjectRecord
    view_paths: list[Path]  # 10 image files: ref views 0-4 then query views 0-4
    R_views: torch.Tensor  # (10, 3, 3) object -> camera of each view
    mesh: object | None = None

    def rotation_of(self, path: str | Path) -> torch.Tensor | None:
        """The pose of an image file if it is one of the record's views."""
        resolved = Path(path).resolve()
        for v, p in enumerate(self.view_paths):
            if p.resolve() == resolved:
                return self.R_views[v]
        return None

    def load_mesh(self):
        if self.mesh is None:
            self.mesh = record_mesh(self.record, self.spec)
        return self.mesh


def read_record(spec: str) -> RecordViews:
    """``SPLIT_DIR:IDX`` (e.g. ``data/quickstart/unseen:3``) -> the object's views and poses."""
    from nope_pl.data.dataset import DatasetError, read_split, view_image_path

    split_dir, sep, idx_text = spec.rpartition(":")
    if not sep or not idx_text.isdigit():
        raise InputError(
            f"--record {spec!r}: expected SPLIT_DIR:IDX, e.g. data/quickstart/unseen:0"
        )
    split_dir = Path(split_dir)
    try:
        index = read_split(split_dir.parent, split_dir.name)
    except DatasetError as e:
        raise InputError(f"--record {spec}: {e}") from e
    idx = int(idx_text)
    if idx >= len(index):
        raise InputError(f"--record {spec}: index {idx} out of range ({len(index)} objects)")
    record = index.records[idx]
    paths = [view_image_path(index.root, record.idx, v) for v in range(10)]
    return RecordViews(spec, record, paths, index.T_cam_obj[idx, :, :3, :3].float())


def record_mesh(record, spec: str = "--record"):
    """Rebuild the mesh of a dataset record from its ``mesh_source``."""
    from nope_pl.render import load_record_mesh

    try:
        return load_record_mesh(record.raw)
    except Exception as e:  # no mesh_source, a moved mesh file, an unknown category...
        raise InputError(f"--record {spec}: cannot rebuild the object's mesh ({e})") from e


@dataclass
class PairSpec:
    """One (reference, query) pair as given on the command line or in a CSV row."""

    id: str
    ref: str | None
    query: str
    ref_mask: str | None = None
    query_mask: str | None = None
    ref_bbox: str | None = None
    query_bbox: str | None = None
    ref_elevation_deg: float | None = None
    ref_pose: str | None = None
    query_pose: str | None = None
    where: str = ""  # "" or "pairs.csv row 3: " for messages
    extras: dict = field(default_factory=dict)


def read_pairs(path: str | Path) -> list[PairSpec]:
    """The batch CSV (columns :data:`PAIR_COLUMNS`, header required)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"--pairs {path}: file not found")
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        columns = [c.strip() for c in reader.fieldnames or []]
        unknown = sorted(set(columns) - set(PAIR_COLUMNS))
        if unknown:
            raise InputError(
                f"--pairs {path}: unknown column(s) {unknown}; allowed: {PAIR_COLUMNS}"
            )
        if "query" not in columns:
            raise InputError(f"--pairs {path}: a 'query' column is required (header row)")
        rows = [{k.strip(): (v or "").strip() for k, v in row.items() if k} for row in reader]
    if not rows:
        raise InputError(f"--pairs {path}: no rows")
    base = path.parent

    def resolve(value: str) -> str | None:
        return None if not value else str(base / value)

    pairs, ids = [], set()
    for i, row in enumerate(rows, start=2):  # line numbers: the header is line 1
        where = f"--pairs {path} line {i}: "
        if not row.get("query"):
            raise InputError(f"{where}empty 'query'")
        pair_id = row.get("id") or f"{i - 1:04d}"
        if pair_id in ids or "/" in pair_id or pair_id in (".", ".."):
            raise InputError(f"{where}id {pair_id!r} is repeated or not a folder name")
        ids.add(pair_id)
        elevation = row.get("ref_elevation_deg") or None
        try:
            elevation = None if elevation is None else float(elevation)
        except ValueError:
            raise InputError(f"{where}ref_elevation_deg {elevation!r} is not a number") from None
        pairs.append(
            PairSpec(
                id=pair_id,
                ref=resolve(row.get("ref", "")),
                query=resolve(row["query"]),
                ref_mask=resolve(row.get("ref_mask", "")),
                query_mask=resolve(row.get("query_mask", "")),
                ref_bbox=row.get("ref_bbox") or None,
                query_bbox=row.get("query_bbox") or None,
                ref_elevation_deg=elevation,
                ref_pose=resolve(row.get("ref_pose", "")),
                query_pose=resolve(row.get("query_pose", "")),
                where=where,
            )
        )
    return pairs


# ------------------------------------------------------------------------------ running


class PoseRunner:
    """Everything shared by the pairs of one invocation: model, templates, record, mesh."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.cad = bool(args.cad_mesh or args.cad)
        self.record = read_record(args.record) if args.record else None
        self.mesh = None
        if args.cad_mesh or args.mesh:
            from nope_pl.inference.cad import load_mesh

            flag = "--cad-mesh" if args.cad_mesh else "--mesh"
            self.mesh = load_mesh(args.cad_mesh or args.mesh, name=flag, up_axis=args.up_axis)
        elif self.record is not None and (self.cad or self.record.record.raw.get("mesh_source")):
            self.mesh = self.record.load_mesh()
        self.symmetry = self.record.record.symmetry if self.record is not None else Symmetry()
        temperature = args.temperature
        if temperature is not None and temperature != "auto":
            try:
                temperature = float(temperature)
            except ValueError:
                raise InputError(f"--temperature {temperature!r}: a number or 'auto'") from None
        if self.cad:
            self.estimator = self._cad_estimator(temperature or "auto")
        else:
            if not args.ckpt:
                from nope_pl.inference.shipped import DEFAULT_MODEL, shipped_names

                if DEFAULT_MODEL not in shipped_names():
                    raise InputError(f"--ckpt is required: this installation has no default model "
                                     f"{DEFAULT_MODEL!r} (or --cad-mesh MESH for CAD templates)")
                args.ckpt = DEFAULT_MODEL
            from nope_pl.inference.nope import NopePoseEstimator

            self.estimator = NopePoseEstimator.from_checkpoint(
                args.ckpt,
                args.image_size,
                device=args.device,
                encoder=args.encoder,
                elevation_head=args.elevation_head,
                bank_dtype=args.bank_dtype,
                level=args.level,
                k=args.topk,
                temperature=temperature,
                margin=args.margin,
            )
        self.image_size = self.estimator.image_size
        self._banks: dict[tuple, object] = {}

    def _cad_estimator(self, temperature):
        from nope_pl.inference.cad import CadPoseEstimator

        args = self.args
        if self.mesh is None:
            raise InputError("--cad needs the object's mesh: --cad-mesh MESH, --mesh or --record")
        if args.encoder == "pixels":
            from nope_pl.inference.cad import PixelEncoder

            encoder, image_size = PixelEncoder(), args.image_size or EMBEDDED_IMAGE_SIZE
        elif args.ckpt:  # the checkpoint's encoder (or --encoder) and input size
            from nope_pl.inference.nope import NopePoseEstimator

            nope = NopePoseEstimator.from_checkpoint(
                args.ckpt, args.image_size, device=args.device, encoder=args.encoder
            )
            encoder, image_size = nope.model.encoder, nope.image_size
        else:
            from nope_pl.models.encoder import FrozenEncoder

            try:
                encoder = FrozenEncoder(args.encoder or "embedded").to(args.device)
            except FileNotFoundError as e:
                raise InputError(f"--encoder: {e}") from e
            image_size = args.image_size or EMBEDDED_IMAGE_SIZE
        return CadPoseEstimator(
            encoder,
            self.mesh,
            image_size,
            level=args.level,
            hemisphere=args.hemisphere,
            k=args.topk,
            temperature=temperature,
            margin=args.margin,
            device=args.device,
        )

    # -------------------------------------------------------------- one pair
    def _load(self, path, mask, bbox, name) -> PreparedImage:
        return load_image(path, self.image_size, mask, bbox, self.args.margin, name)

    def _pose(self, path_image: str | None, pose_file: str | None, name: str):
        """Known rotation of an image: its pose file, else its record view, else None."""
        if pose_file:
            return read_pose_file(pose_file, name)
        if path_image and self.record is not None:
            return self.record.rotation_of(path_image)
        return None

    def run(self, pair: PairSpec, out_dir: Path) -> dict:
        """Estimate one pair, write its files, return its pose.json record."""
        w = pair.where
        try:
            with warnings.catch_warnings():  # printed below, once every input is known good
                warnings.simplefilter("ignore", InputWarning)
                query = self._load(pair.query, pair.query_mask, pair.query_bbox, "--query")
                ref = None
                if pair.ref:
                    ref = self._load(pair.ref, pair.ref_mask, pair.ref_bbox, "--ref")
            R_ref = self._pose(pair.ref, pair.ref_pose, "--ref-pose")
            R_query_true = self._pose(pair.query, pair.query_pose, "--query-pose")
        except InputError as e:
            raise InputError(f"{w}{e}") from e
        for image in (ref, query):
            for message in image.warnings if image is not None else ():
                print(f"warning: {w}{message}", file=sys.stderr)
        if self.cad:
            result = self.estimator.estimate(query, R_ref=R_ref, reference=ref)
        else:
            if ref is None:
                raise InputError(f"{w}--ref is required (NOPE needs a reference image)")
            bank = self._reference_bank(ref, pair, R_ref)
            result = self.estimator.match(bank, query)
        if R_query_true is not None and (result.frame == "absolute" or R_ref is not None):
            result.compare(R_query_true, R_ref, self.symmetry)
        result.extras = {
            "image_size": self.image_size,
            "crop_margin": self.args.margin,  # null: whole images (--no-crop)
            "inputs": {
                name: None
                if img is None
                else {
                    "path": img.source,
                    "bbox": list(img.bbox),
                    "crop_box": list(img.crop_box),
                    "source_size": list(img.source_size),
                    "warnings": list(img.warnings),
                }
                for name, img in (("ref", ref), ("query", query))
            },
            **({"checkpoint": str(self.args.ckpt)} if self.args.ckpt else {}),
            **({"bank_dtype": self.estimator.bank_dtype} if hasattr(self.estimator, "bank_dtype") else {}),
            **({"record": self.record.spec} if self.record is not None else {}),
        }
        out_dir.mkdir(parents=True, exist_ok=True)
        record = result.to_dict()
        atomic_write_json(out_dir / "pose.json", record)  # strict JSON: no NaN can slip in
        if not self.args.no_figure:
            self._figures(result, ref, query, R_ref, R_query_true, out_dir, pair)
        return record

    def _reference_bank(self, ref: PreparedImage, pair: PairSpec, R_ref):
        """The template bank of a reference, predicted once per distinct reference."""
        polar = None if pair.ref_elevation_deg is None else 90.0 - pair.ref_elevation_deg
        try:
            setting = resolve_template_setting(self.args.templates, R_ref is not None, polar is not None)
        except ValueError as e:  # the library names parameters; say which flags give them
            flags = str(e).replace("(R_ref)", "(--ref-pose or a --record view)").replace(
                "(polar_deg)", "(--ref-elevation-deg)")
            raise InputError(f"{pair.where}--templates {self.args.templates}: {flags}") from e
        estimate = self.args.templates == "auto"  # nothing known: estimate the elevation
        if setting == "reference_frame":
            polar = None
        if setting == "reference_frame_hint" and polar is None:
            from nope_pl.geometry import camera_polar_deg

            polar = float(camera_polar_deg(R_ref))
        R_bank = R_ref if setting == "benchmark" else None
        key = (
            ref.source,
            pair.ref_mask,
            pair.ref_bbox,
            setting,
            polar,
            None if R_bank is None else tuple(R_bank.flatten().tolist()),
        )
        if key not in self._banks:
            self._banks[key] = self.estimator.reference_bank(ref, R_bank, polar, estimate)
        return self._banks[key]

    def _figures(self, result, ref, query, R_ref, R_query_true, out_dir: Path, pair) -> None:
        from nope_pl.inference.figures import save_result_figure
        from nope_pl.inference.visual_check import save_visual_check

        R_query_pred = result.R_query
        if R_query_pred is None and R_ref is not None and result.frame == "relative":
            R_query_pred = result.R_query_ref @ R_ref  # reference_frame templates, pose known
        best = None
        if result.frame == "absolute" and ref is None:
            best = self.estimator.templates.images[result.pred_idx]
        title = f"{Path(pair.query).name}: {result.mode}, {result.template_setting} templates"
        save_result_figure(
            out_dir / "pose.png",
            result,
            query.image,
            None if ref is None else ref.image,
            best,
            title=title,
        )
        if self.mesh is not None and R_query_pred is not None:
            save_visual_check(
                out_dir / "check.png",
                query,
                self.mesh,
                R_query_pred,
                R_query_true,
                title=title,
                margin=self.args.margin,
            )
        elif self.mesh is not None:
            print(
                f"{pair.where}note: no check.png: the predicted absolute pose needs the "
                "reference pose (--ref-pose or a --record view)",
                file=sys.stderr,
            )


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
    if not 0 <= args.level <= 4:
        parser.error(f"--level {args.level}: icosphere levels are 0-4")
    if args.topk < 1:
        parser.error(f"--topk {args.topk}: must be at least 1")
    if args.margin < 0:
        parser.error(f"--margin {args.margin}: must be >= 0")
    if args.ref_elevation_deg is not None and not -90 <= args.ref_elevation_deg <= 90:
        parser.error(f"--ref-elevation-deg {args.ref_elevation_deg}: must be in [-90, 90]")
    if args.image_size is not None and args.image_size < 1:
        parser.error(f"--image-size {args.image_size}: must be positive")
    if args.no_crop:
        args.margin = None
    try:
        return _run(args)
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
    "id", "ref", "query", "status", "score", "num_modes", "is_ambiguous", "error_deg",
    "rotation", "message",
)  # fmt: skip


def _run(args: argparse.Namespace) -> int:
    if args.pairs and (args.ref or args.query):
        raise InputError("--pairs replaces --ref/--query: give one or the other")
    sequence = args.query_dir or args.query_video
    if sequence and (args.query or args.pairs):
        raise InputError("--query-dir/--query-video replace --query and --pairs: give one of them")
    if args.query_dir and args.query_video:
        raise InputError("give one of --query-dir or --query-video")
    out = Path(args.out)
    runner = PoseRunner(args)
    if sequence:
        return _run_sequence(args, runner, out)
    if not args.pairs:
        record = runner.run(_single_pair(args, runner.record), out)
        _print_result(record, out)
        return 0
    pairs = read_pairs(args.pairs)
    rows, failed = [], 0
    for pair in pairs:
        try:
            rows.append(_summary_row(pair, runner.run(pair, out / pair.id), None))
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


def _run_sequence(args: argparse.Namespace, runner: PoseRunner, out: Path) -> int:
    """One reference, every frame of a folder or video: the bank once, one record per frame."""
    import time

    from nope_pl.inference.sequence import iter_frames, track, write_sequence

    if runner.cad or not args.ref:
        raise InputError("--query-dir/--query-video need NOPE (not --cad) and one --ref")
    pair = _single_pair(argparse.Namespace(**{**vars(args), "query": args.ref}), runner.record)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        ref = runner._load(pair.ref, pair.ref_mask, pair.ref_bbox, "--ref")
    for message in ref.warnings:
        print(f"warning: {message}", file=sys.stderr)
    R_ref = runner._pose(pair.ref, pair.ref_pose, "--ref-pose")
    start = time.perf_counter()
    bank = runner._reference_bank(ref, pair, R_ref)
    bank_s = time.perf_counter() - start
    frames = iter_frames(args.query_dir, args.query_video, args.every, args.max_frames)
    result = track(runner.estimator, bank, frames, bbox=args.query_bbox)
    result.bank_s = bank_s
    write_sequence(result, out, bank.ref_elevation)
    print(f"{len(result.records)} frames: bank {bank_s:.2f} s once, then {result.fps:.1f} frames/s "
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
