"""Validate a dataset in the project's layout and report every problem at once.

``python -m nope_pl check-data DIR`` runs :func:`check_dataset` with ``deep=True``: every file
of every split is opened. ``fit``, ``test`` and ``sweep`` run the same checks with
``deep=False`` before they start (:func:`require_valid_split`): metadata, file presence and
every pose up front, for the cost of a directory listing; the pixels are then checked lazily
by the reader, which names the file it cannot decode.

What is checked (each problem names the file and what is wrong):

- ``metaData_shapeNet.json``: present, valid JSON, a non-empty list of records with
  ``category``, ``category_name``, ``obj_id``, a readable ``symmetry``; unique ``obj_id``;
- one image folder per record and no folder without a record;
- per folder: ``poses.npz`` with ``ref`` and ``query`` of shape (5, 4, 4), every pose finite,
  a rotation (det +1) with bottom row ``[0, 0, 0, 1]`` (:func:`nope_pl.geometry.pose_problem`,
  the rule of ``pose --ref-pose``), a finite ``K``; the 10 view PNGs; no other files (left-over
  temporary files of an interrupted job included);
- deep: every PNG decodes completely (truncated files are caught), 8-bit RGBA or RGB, has a
  non-empty, not-full object mask that does not touch the image border (object cut);
- latent cache files (``.latents/<split>-<key>.pt``): their shape matches the split
  (objects x 10 views) and, where the writer recorded it, the dataset's content fingerprint.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nope_pl.data.dataset import DatasetError
from nope_pl.data.format import (
    METADATA_NAME,
    POSES_NAME,
    RECORD_NAME,
    VIEWS_PER_KIND,
    object_dir,
    view_file_name,
    view_image_path,
)
from nope_pl.geometry import Symmetry, pose_problem

__all__ = ["Problem", "check_dataset", "check_split", "find_splits", "require_valid_split"]

#: how many problems a training/evaluation command lists before "... and N more"
MAX_LISTED = 20


@dataclass(frozen=True)
class Problem:
    path: Path
    message: str

    def __str__(self) -> str:
        return f"{self.path}: {self.message}"


def find_splits(root: str | Path) -> list[Path]:
    """Split folders under ``root`` (folders holding the metadata file), or ``root`` itself."""
    root = Path(root)
    if (root / METADATA_NAME).is_file():
        return [root]
    return sorted(p for p in root.iterdir() if p.is_dir() and (p / METADATA_NAME).is_file()) \
        if root.is_dir() else []


def _expected_files() -> set[str]:
    return {POSES_NAME, RECORD_NAME, *(view_file_name(v) for v in range(2 * VIEWS_PER_KIND))}


def _read_metadata(split_root: Path, problems: list[Problem]) -> list[dict] | None:
    meta_path = split_root / METADATA_NAME
    try:
        entries = json.loads(meta_path.read_text())
    except FileNotFoundError:
        problems.append(Problem(meta_path, "metadata file not found"))
        return None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        problems.append(Problem(meta_path, f"not valid JSON ({e})"))
        return None
    if not isinstance(entries, list) or not entries:
        problems.append(Problem(meta_path, "expected a non-empty list of object records"))
        return None
    seen: dict[str, int] = {}
    for idx, entry in enumerate(entries):
        if not isinstance(entry, dict):
            problems.append(Problem(meta_path, f"record {idx} is not an object"))
            continue
        missing = [k for k in ("category", "category_name", "obj_id") if k not in entry]
        if missing:
            problems.append(Problem(meta_path, f"record {idx} lacks field(s) {missing}"))
        try:
            Symmetry.from_dict(entry.get("symmetry"))
        except (KeyError, TypeError, ValueError) as e:
            problems.append(Problem(meta_path, f"record {idx} has a bad symmetry ({e})"))
        obj_id = entry.get("obj_id")
        if obj_id is not None:
            if obj_id in seen:
                problems.append(Problem(meta_path, f"record {idx} repeats obj_id {obj_id!r} "
                                                   f"of record {seen[obj_id]}"))
            seen.setdefault(obj_id, idx)
    return entries


def _check_poses(path: Path, problems: list[Problem]) -> None:
    try:
        with np.load(path) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except Exception as e:  # truncated zip, not an npz
        problems.append(Problem(path, f"not a readable .npz ({str(e).splitlines()[0] if str(e) else type(e).__name__})"))
        return
    for key in ("ref", "query"):
        if key not in arrays:
            problems.append(Problem(path, f"array {key!r} is missing"))
            continue
        if arrays[key].shape != (VIEWS_PER_KIND, 4, 4):
            problems.append(Problem(path, f"array {key!r} must have shape (5, 4, 4), got "
                                          f"{arrays[key].shape}"))
            continue
        for v, T in enumerate(arrays[key]):
            problem = pose_problem(np.asarray(T, dtype=np.float64))
            if problem is not None:
                problems.append(Problem(path, f"{key}[{v}] (T_cam_obj) {problem}"))
    if "K" in arrays and not np.isfinite(arrays["K"]).all():
        problems.append(Problem(path, "array 'K' has non-finite entries (NaN or inf)"))


def _check_png(path: Path, problems: list[Problem]) -> None:
    """Decode completely (truncation raises), mode, mask not empty/full, not cut by the border."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            im.load()  # the whole stream: a truncated file fails here
            mode = im.mode
            array = np.asarray(im)
        _check_png_crc(path)
    except Exception as e:
        problems.append(Problem(path, f"not a decodable image ({str(e) or type(e).__name__})"))
        return
    if mode not in ("RGBA", "RGB"):
        problems.append(Problem(path, f"mode {mode}, expected 8-bit RGBA (or RGB on black)"))
        return
    mask = array[..., 3] > 127 if mode == "RGBA" else array.max(axis=2) > 0
    if not mask.any():
        problems.append(Problem(path, "empty object mask (no object pixel)"))
    elif mask.all():
        problems.append(Problem(path, "full object mask (every pixel is object: no background)"))
    elif mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any():
        problems.append(Problem(path, "object cut by the image border (mask touches the edge)"))


def _check_png_crc(path: Path) -> None:
    """Every PNG chunk's CRC, which Pillow does not check for the image data chunks."""
    data = path.read_bytes()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG file")
    pos, end_seen = 8, False
    while pos + 8 <= len(data):
        length = int.from_bytes(data[pos:pos + 4], "big")
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        crc = data[pos + 8 + length:pos + 12 + length]
        if len(body) != length or len(crc) != 4:
            raise ValueError("truncated PNG")
        if zlib.crc32(kind + body) != int.from_bytes(crc, "big"):
            raise ValueError(f"corrupt PNG chunk {kind.decode(errors='replace')}")
        pos += 12 + length
        if kind == b"IEND":
            end_seen = True
            break
    if not end_seen:
        raise ValueError("truncated PNG (no IEND chunk)")


def check_split(split_root: str | Path, deep: bool = True, progress: bool = False) -> list[Problem]:
    """Every problem of one split folder (see the module docstring)."""
    split_root = Path(split_root)
    problems: list[Problem] = []
    entries = _read_metadata(split_root, problems)
    if entries is None:
        return problems
    images = split_root / "images"
    expected = _expected_files()
    folders = {p.name for p in images.iterdir() if p.is_dir()} if images.is_dir() else set()
    wanted = {f"{idx:06d}" for idx in range(len(entries))}
    for name in sorted(folders - wanted):
        problems.append(Problem(images / name, "image folder without a metadata record "
                                               f"(the metadata lists {len(entries)} objects)"))
    indices = range(len(entries))
    if progress:
        from nope_pl.progress import progress_iter

        indices = progress_iter(indices, desc=f"check {split_root.name}", unit="obj")
    for idx in indices:
        folder = object_dir(split_root, idx)
        if not folder.is_dir():
            obj = entries[idx].get("obj_id") if isinstance(entries[idx], dict) else None
            problems.append(Problem(folder, f"missing: the images of record {idx} ({obj!r})"))
            continue
        present = {p.name for p in folder.iterdir()}
        for name in sorted(present - expected):
            what = "left-over temporary file of an interrupted job" if ".tmp" in name else "unexpected file"
            problems.append(Problem(folder / name, what))
        poses = folder / POSES_NAME
        if POSES_NAME not in present:
            problems.append(Problem(poses, "missing"))
        else:
            _check_poses(poses, problems)
        for v in range(2 * VIEWS_PER_KIND):
            view = view_image_path(split_root, idx, v)
            if view.name not in present:
                problems.append(Problem(view, "missing view image"))
            elif deep:
                _check_png(view, problems)
    if deep:
        _check_cache_files(split_root, len(entries), problems)
    return problems


def _check_cache_files(split_root: Path, num_objects: int, problems: list[Problem]) -> None:
    import torch

    cache_dir = split_root.parent / ".latents"
    if not cache_dir.is_dir():
        return
    fingerprint = None
    for path in sorted(cache_dir.glob(f"{split_root.name}-*.pt")):
        try:
            latents = torch.load(path, map_location="cpu", mmap=True, weights_only=True)
        except Exception as e:
            problems.append(Problem(path, f"unreadable latent cache file ({str(e).splitlines()[0]})"))
            continue
        shape = tuple(getattr(latents, "shape", ()))
        if len(shape) < 2 or shape[0] != num_objects or shape[1] != 2 * VIEWS_PER_KIND:
            problems.append(Problem(path, f"latent cache of shape {shape} does not match the split "
                                          f"({num_objects} objects x {2 * VIEWS_PER_KIND} views); "
                                          "delete it"))
            continue
        info = path.with_suffix(".json")
        if info.is_file():
            if fingerprint is None:
                from nope_pl.data.dataset import read_split
                from nope_pl.data.latent_cache import dataset_fingerprint

                fingerprint = dataset_fingerprint(read_split(split_root.parent, split_root.name))
            recorded = json.loads(info.read_text()).get("dataset_fingerprint")
            if recorded != fingerprint:
                problems.append(Problem(path, "latent cache of another version of this dataset "
                                              "(its content fingerprint differs); delete it"))


def check_dataset(root: str | Path, deep: bool = True, progress: bool = False) -> list[Problem]:
    """Every problem of every split under ``root`` (a dataset root or one split folder)."""
    root = Path(root)
    splits = find_splits(root)
    if not splits:
        return [Problem(root, f"no split found (expected <split>/{METADATA_NAME}, "
                              "docs/dataset_format.md)")]
    return [p for split in splits for p in check_split(split, deep=deep, progress=progress)]


def require_valid_split(root: str | Path, split: str) -> None:
    """The cheap checks of one split (no pixels); a DatasetError listing every problem found."""
    problems = check_split(Path(root) / split, deep=False)
    if not problems:
        return
    listed = "; ".join(str(p) for p in problems[:MAX_LISTED])
    more = f"; ... and {len(problems) - MAX_LISTED} more" if len(problems) > MAX_LISTED else ""
    raise DatasetError(
        f"{len(problems)} problem(s) in split {split!r} of {root}: {listed}{more} "
        f"(`python -m nope_pl check-data {root}` lists them all)"
    )


def main(argv: list[str] | None = None) -> int:
    """``python -m nope_pl check-data DIR``: every problem, one line each; exit 1 if any."""
    import argparse
    import sys

    p = argparse.ArgumentParser(
        prog="python -m nope_pl check-data",
        description="Validate a dataset in the project's layout (docs/dataset_format.md) and "
                    "list every problem, each with its file. Exit status 1 when any is found.",
    )
    p.add_argument("dir", help="dataset root (holding <split>/metaData_shapeNet.json) or one split")
    p.add_argument("--quick", action="store_true",
                   help="skip decoding the images (what fit/test/sweep check before they start)")
    args = p.parse_args(argv)
    root = Path(args.dir)
    if not root.exists():
        print(f"error: {root}: no such directory", file=sys.stderr)
        return 2
    splits = find_splits(root)
    problems = check_dataset(root, deep=not args.quick, progress=True)
    for problem in problems:
        print(problem)
    names = ", ".join(s.name for s in splits) or "none"
    if problems:
        files = len({p.path for p in problems})
        print(f"{len(problems)} problem(s) in {files} file(s); splits checked: {names}", file=sys.stderr)
        return 1
    print(f"{root}: no problem found (splits: {names}; {'quick' if args.quick else 'every image decoded'})")
    return 0
