"""``python -m nope_pl render`` and ``python -m nope_pl preview``.

Options may come from a YAML ``--config`` (keys = option names with underscores); options given
on the command line override the file.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from nope_pl.data.format import RENDER_IMAGE_SIZE
from nope_pl.render.sources import SOURCES

__all__ = ["main", "preview_main", "build_render_parser", "build_preview_parser"]

_RENDER_DEFAULTS = {
    "image_size": RENDER_IMAGE_SIZE,
    "seed": 0,
    "workers": 2,
    "source": "procedural",
    "source_root": None,
    "categories": None,
    "up_axis": "z",
    "supersample": 2,
    "splits": None,
    "overwrite": False,
    "progress": True,
}


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def build_render_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m nope_pl render",
        description="Render the synthetic NOPE benchmark (train / novel_instances / unseen) to "
        "disk in the layout of docs/dataset_format.md. Re-running resumes an interrupted run "
        "and is a no-op on a complete dataset.",
        argument_default=argparse.SUPPRESS,
    )
    p.add_argument(
        "--config", type=Path, metavar="FILE", help="YAML file with any of the options below"
    )
    p.add_argument("--out", type=Path, metavar="DIR", help="dataset root (one folder per split)")
    p.add_argument(
        "--objects-per-category", type=int, metavar="N", help="objects per category, every split"
    )
    p.add_argument(
        "--train", type=int, dest="n_train", metavar="N", help="objects per category in train"
    )
    p.add_argument(
        "--novel-instances",
        type=int,
        dest="n_novel_instances",
        metavar="N",
        help="objects per category in novel_instances",
    )
    p.add_argument(
        "--unseen", type=int, dest="n_unseen", metavar="N", help="objects per category in unseen"
    )
    p.add_argument(
        "--splits", type=_csv, metavar="A,B", help="comma-separated subset of the splits to render"
    )
    p.add_argument(
        "--image-size", type=int, metavar="S", help=f"square image side in pixels (default {RENDER_IMAGE_SIZE})"
    )
    p.add_argument("--seed", type=int, metavar="N", help="dataset seed (default 0)")
    p.add_argument(
        "--workers", type=int, metavar="N", help="worker processes, 0 = in-process (default 2)"
    )
    p.add_argument(
        "--source",
        choices=SOURCES,
        help="mesh source (default procedural; composite: random upright composites of "
        "primitives stacked on a base, framed: random composites raised on legs, a pedestal or "
        "runners, bilateral: random mirror-symmetric composites with unlike ends, faced: plain "
        "bodies whose front carries the details; each a shape "
        "family that is no benchmark category, one category of its name, with "
        "--train-categories all)",
    )
    p.add_argument(
        "--source-root",
        type=Path,
        metavar="DIR",
        help="folder of <category>/*.obj|ply|glb|stl, or the ShapeNetCore.v2 root",
    )
    p.add_argument(
        "--categories", type=_csv, metavar="A,B", help="comma-separated category names to keep"
    )
    p.add_argument("--up-axis", choices=["x", "y", "z"], help="up axis of folder meshes")
    p.add_argument(
        "--train-categories",
        choices=["protocol", "all"],
        help="train split: the paper's 13 training categories (protocol, default) or all 23 "
        "(for a model meant for users; unseen-category training instances are disjoint from "
        "the unseen split's)",
    )
    p.add_argument(
        "--supersample",
        type=int,
        metavar="K",
        help="anti-aliasing: render at this multiple of the size (default 2, 1 = off)",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace a dataset rendered with other settings"
    )
    p.add_argument(
        "--shard",
        type=_shard,
        metavar="I/N",
        help="render only shard I of N (0 <= I < N): N jobs on one output folder make one "
        "dataset without overlap; re-run without --shard once all are done to index it",
    )
    p.add_argument("--no-progress", action="store_false", dest="progress", help="no progress bar")
    return p


def _shard(text: str) -> tuple[int, int]:
    try:
        index, count = (int(t) for t in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected I/N, e.g. 0/4") from None
    if count < 1 or not 0 <= index < count:
        raise argparse.ArgumentTypeError(f"{text!r}: need N >= 1 and 0 <= I < N")
    return index, count


def _load_config(path: Path | None) -> dict:
    if path is None:
        return {}
    import yaml

    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of options")
    return {k.replace("-", "_"): v for k, v in data.items()}


def resolve_render_options(argv: list[str]) -> dict:
    """Defaults < config file < command line; returns render_dataset keyword arguments."""
    args = vars(build_render_parser().parse_args(argv))
    opts = {**_RENDER_DEFAULTS, **_load_config(args.pop("config", None)), **args}
    counts = opts.pop("objects_per_category", None)
    per_split = {s: opts.pop(f"n_{s}", None) for s in ("train", "novel_instances", "unseen")}
    if isinstance(counts, dict):
        per_split = {**counts, **{k: v for k, v in per_split.items() if v is not None}}
        counts = None
    if any(v is not None for v in per_split.values()):
        base = counts
        counts = {k: (v if v is not None else base) for k, v in per_split.items()}
        counts = {k: v for k, v in counts.items() if v is not None}
    if counts is None:
        raise SystemExit(
            "error: give --objects-per-category N (or --train/--novel-instances/--unseen)"
        )
    if opts.get("out") is None:
        raise SystemExit("error: --out DIR is required")
    opts["out_dir"] = Path(opts.pop("out"))
    opts["objects_per_category"] = counts
    return opts


def main(argv: list[str]) -> int:
    from nope_pl.render.dataset import DatasetRenderError, describe, render_dataset
    from nope_pl.render.renderer import EGLUnavailableError

    opts = resolve_render_options(argv)
    t0 = time.perf_counter()
    try:
        out = render_dataset(**opts)
    except EGLUnavailableError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    except DatasetRenderError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    if opts.get("shard") is not None:
        i, n = opts["shard"]
        print(f"shard {i}/{n} done ({time.perf_counter() - t0:.1f} s); once every shard is done, "
              "the same command without --shard indexes the dataset (a no-op if complete)")
        return 0
    print(describe(out))
    print(f"dataset at {out} ({time.perf_counter() - t0:.1f} s)")
    return 0


def build_preview_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m nope_pl preview",
        description="Contact sheet of every category (a few instances from several views), or "
        "with --templates one object rendered at every template viewpoint.",
    )
    p.add_argument("--out", type=Path, default=Path("preview.png"), help="PNG to write")
    p.add_argument("--categories", type=_csv, default=None, help="comma-separated names")
    p.add_argument("--instances", type=int, default=4, help="instances per category")
    p.add_argument("--views", type=int, default=3, help="views per instance (1-4)")
    p.add_argument("--image-size", type=int, default=RENDER_IMAGE_SIZE, help="tile size in pixels")
    p.add_argument("--seed", type=int, default=0,
                   help="dataset seed whose instances to show (procedural categories and the generated "
                   "families; files: the first of each folder)")
    p.add_argument("--source", choices=SOURCES, default="procedural")
    p.add_argument("--source-root", type=Path, default=None)
    p.add_argument("--up-axis", choices=["x", "y", "z"], default="z")
    p.add_argument(
        "--templates",
        action="store_true",
        help="render one object at the template viewpoints instead",
    )
    p.add_argument("--category", default="mug", help="--templates: category of the object")
    p.add_argument("--instance-seed", type=int, default=0, help="--templates: generator seed")
    p.add_argument("--mesh", type=Path, default=None, help="--templates: a mesh file instead")
    p.add_argument("--template-level", "--level", dest="level", type=int, default=2,
                   help="--templates: icosphere level (2: ~337; --level is its old name)")
    p.add_argument(
        "--save-dir",
        type=Path,
        default=None,
        help="--templates: also write every template render and their poses here",
    )
    return p


def preview_main(argv: list[str]) -> int:
    from nope_pl.render.dataset import plan_split
    from nope_pl.render.preview import contact_sheet, save_png, template_sheet
    from nope_pl.render.procedural.categories import CATEGORIES
    from nope_pl.render.procedural.composite import COMPOSITE_FAMILIES
    from nope_pl.render.renderer import EGLUnavailableError
    from nope_pl.render.sources import build_mesh, collect_sources, load_mesh_file

    a = build_preview_parser().parse_args(argv)
    try:
        if a.templates:
            if a.mesh is not None:
                mesh = load_mesh_file(a.mesh, a.up_axis)
            else:
                mesh = CATEGORIES[a.category].generate(a.instance_seed).mesh
            sheet = template_sheet(mesh, a.level, a.image_size, a.save_dir)
        else:
            try:
                found = collect_sources(a.source, a.source_root, a.categories, a.up_axis)
            except ValueError as e:  # a missing --source-root
                raise SystemExit(f"error: {e}") from None
            if found is not None and a.source in COMPOSITE_FAMILIES:
                # a generated family: the first training objects a render with --seed holds
                meshes: dict | None = {}
                for spec in plan_split("train", a.instances, a.seed, found, train_categories="all"):
                    meshes.setdefault(spec.category_name, []).append(build_mesh(spec.mesh_source)[0])
            else:  # files: the first of each category folder
                meshes = None if found is None else {
                    c: [build_mesh(s.mesh_source)[0] for s in srcs[: a.instances]]
                    for c, srcs in found.items()
                }
            sheet = contact_sheet(a.categories, a.instances, a.views, a.image_size, a.seed, meshes)
    except EGLUnavailableError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    print(f"wrote {save_png(a.out, sheet)} ({sheet.shape[1]}x{sheet.shape[0]})")
    return 0
