"""Mirrored datasets: every object of a rendered split reflected, at no rendering cost.

A view flipped left-right is an exact view of the object's mirror image: with ``S =
diag(-1, 1, 1)`` (the camera's x axis negated, which is what flipping the image does) and ``M =
diag(1, -1, 1)`` (a reflection of the object across its x-z plane, so +z stays up),

    S (R x + t) = (S R M) (M x) + S t,

so the flipped image shows the mirrored object ``M x`` under the pose ``R' = S R M``, ``t' = S
t``, a proper rotation again (``det = +1``). The camera centre goes to ``M c``: still on the
upper hemisphere, at the same elevation and distance, with no roll (the camera's y axis and the
object's up axis are both kept). Relative rotations between two views become ``S R_q R_r^T S``.

For the principal point: pixel ``u`` goes to ``W - 1 - u`` (pixel centres at integers, as
``K`` is written by ``render``), so ``c_x' = W - 1 - c_x`` (unchanged for a centred camera).

An asymmetric object's mirror is a new shape (a left-handed mug, a car with its details
reflected); a bilaterally symmetric object's mirror is the object itself, seen from the
mirrored camera: for those the mirrored split adds views, not shapes. Either way the new split
is a valid training split of the same categories (`data.extra_train_roots`), with exact poses.

    python -m nope_pl mirror data/scaling_objects500 data/scaling_objects500_mirror --splits train

Each object folder is written atomically and skipped when already there, so an interrupted run
resumes; the metadata file is assembled when every object is present.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import cv2
import numpy as np

from nope_pl.atomic import atomic_directory, atomic_write_json, atomic_write_text
from nope_pl.data.format import (
    MANIFEST_NAME,
    METADATA_NAME,
    POSES_NAME,
    RECORD_NAME,
    VIEWS_PER_KIND,
    object_dir,
    view_file_name,
)
from nope_pl.errors import NopeError
from nope_pl.progress import progress_iter
from nope_pl.render.dataset import _recorded_obj_id

__all__ = [
    "CAMERA_FLIP",
    "MIRROR_SUFFIX",
    "OBJECT_MIRROR",
    "MirrorError",
    "mirror_axis",
    "main",
    "mirror_dataset",
    "mirror_pose",
    "mirror_record",
    "mirror_split",
]

#: the camera-frame effect of flipping an image left-right
CAMERA_FLIP = np.diag([-1.0, 1.0, 1.0])
#: the object-frame reflection a flipped view shows (across the x-z plane: +z stays up)
OBJECT_MIRROR = np.diag([1.0, -1.0, 1.0])
#: appended to each object's ``obj_id`` (ids stay distinct from the source's)
MIRROR_SUFFIX = "_mirror"


class MirrorError(NopeError):
    """A source dataset that cannot be mirrored (named, with what is wrong)."""


def mirror_pose(T: np.ndarray) -> np.ndarray:
    """(..., 4, 4) ``T_cam_obj`` -> the pose of the mirrored object in the flipped image."""
    T = np.asarray(T, dtype=np.float64)
    out = T.copy()
    out[..., :3, :3] = CAMERA_FLIP @ T[..., :3, :3] @ OBJECT_MIRROR
    out[..., :3, 3] = (CAMERA_FLIP @ T[..., :3, 3:])[..., 0]
    return out


def mirror_intrinsics(K: np.ndarray, width: int) -> np.ndarray:
    """``K`` of the flipped image (pixel centres at integers: ``c_x -> W - 1 - c_x``)."""
    K = np.array(K, dtype=np.float64)
    K[0, 2] = width - 1 - K[0, 2]
    if K[0, 1] != 0:
        K[0, 1] = -K[0, 1]  # a skew term changes sign with the x axis
    return K


def mirror_axis(axis) -> tuple[float, float, float]:
    """A direction of the object frame (a symmetry axis) in the mirrored object's frame."""
    return tuple(float(a) + 0.0 for a in OBJECT_MIRROR @ np.asarray(axis, dtype=np.float64))  # no -0.0


def mirror_record(record: dict) -> dict:
    """The object record of the mirrored object: id, mesh source and symmetry axis reflected."""
    out = dict(record)
    out["obj_id"] = f"{record['obj_id']}{MIRROR_SUFFIX}"
    if record.get("mesh_source") is not None:
        out["mesh_source"] = {"kind": "mirror", "of": record["mesh_source"]}
    symmetry = record.get("symmetry")
    if symmetry and symmetry.get("axis") is not None:
        out["symmetry"] = {**symmetry, "axis": list(mirror_axis(symmetry["axis"]))}
    return out


def _read_records(split_dir: Path) -> list[dict]:
    meta = split_dir / METADATA_NAME
    try:
        records = json.loads(meta.read_text())
    except FileNotFoundError:
        raise MirrorError(f"{meta}: missing (is {split_dir} a rendered split? `python -m nope_pl "
                          "render` writes one)") from None
    except json.JSONDecodeError as e:
        raise MirrorError(f"{meta}: not JSON ({e})") from None
    if not isinstance(records, list) or not all(isinstance(r, dict) and "obj_id" in r for r in records):
        raise MirrorError(f"{meta}: expected a list of object records with an obj_id each")
    return records


def _mirror_object(src: Path, dst: Path, record: dict) -> None:
    """One object folder, filled in a temporary folder that then takes the place of ``dst``
    (:func:`~nope_pl.atomic.atomic_directory`: an incomplete ``dst`` is replaced, a failure
    leaves no temporary)."""
    with atomic_directory(dst) as tmp:
        width = None
        for v in range(2 * VIEWS_PER_KIND):
            path = src / view_file_name(v)
            image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if image is None:
                raise MirrorError(f"{path}: missing or not a readable image")
            width = image.shape[1]
            if not cv2.imwrite(str(tmp / path.name), np.ascontiguousarray(image[:, ::-1]),
                               [cv2.IMWRITE_PNG_COMPRESSION, 1]):
                raise OSError(f"could not write {tmp / path.name}")
        try:
            poses = np.load(src / POSES_NAME)
            ref, query, K = poses["ref"], poses["query"], poses["K"]
        except (OSError, KeyError, ValueError) as e:
            raise MirrorError(f"{src / POSES_NAME}: cannot be read as ref/query/K ({e})") from None
        np.savez(tmp / POSES_NAME, ref=mirror_pose(ref).astype(ref.dtype),
                 query=mirror_pose(query).astype(query.dtype),
                 K=mirror_intrinsics(K, width).astype(K.dtype))
        (tmp / RECORD_NAME).write_text(json.dumps(record, indent=1))


def mirror_split(src_split: str | Path, dst_split: str | Path, progress: bool = True) -> int:
    """Mirror every object of one split folder; returns how many objects were written now."""
    src_split, dst_split = Path(src_split), Path(dst_split)
    records = _read_records(src_split)
    mirrored = [mirror_record(r) for r in records]
    images = dst_split / "images"
    images.mkdir(parents=True, exist_ok=True)
    for pattern in (".*.tmp-*", ".*.old-*"):  # left by a killed run (a finished one leaves none)
        for stale in images.glob(pattern):
            shutil.rmtree(stale, ignore_errors=True)
    todo = [i for i, r in enumerate(mirrored)
            if _recorded_obj_id(object_dir(dst_split, i)) != r["obj_id"]]
    items = progress_iter(todo, desc=f"mirror {src_split.name}", unit="obj") if progress else todo
    for i in items:
        src = object_dir(src_split, i)
        if not src.is_dir():
            raise MirrorError(f"{src}: object folder of record {i} ({records[i]['obj_id']}) missing")
        _mirror_object(src, object_dir(dst_split, i), mirrored[i])
    atomic_write_json(dst_split / METADATA_NAME, mirrored, indent=1)
    return len(todo)


def mirror_dataset(src_root: str | Path, dst_root: str | Path, splits: list[str] | None = None,
                   progress: bool = True) -> dict[str, int]:
    """Mirror the named splits (default: every split folder with metadata) of a dataset root."""
    src_root, dst_root = Path(src_root), Path(dst_root)
    if not src_root.is_dir():
        raise MirrorError(f"{src_root}: no such dataset folder")
    if src_root.resolve() == dst_root.resolve():
        raise MirrorError(f"{dst_root}: the mirror must go to another folder than its source")
    if splits is None:
        splits = sorted(p.parent.name for p in src_root.glob(f"*/{METADATA_NAME}"))
        if not splits:
            raise MirrorError(f"{src_root}: no split folder with {METADATA_NAME}")
    for s in splits:
        if not (src_root / s / METADATA_NAME).is_file():
            raise MirrorError(f"{src_root / s}: no such split (no {METADATA_NAME})")
    manifest_path = src_root / MANIFEST_NAME
    source_manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    manifest = {**source_manifest, "mirror_of": str(src_root)}
    dst_manifest = dst_root / MANIFEST_NAME
    if dst_manifest.is_file():
        existing = json.loads(dst_manifest.read_text())
        if existing != manifest:
            raise MirrorError(f"{dst_root} holds another dataset (its {MANIFEST_NAME} differs from "
                              f"the mirror of {src_root}); use another destination")
    dst_root.mkdir(parents=True, exist_ok=True)
    atomic_write_text(dst_manifest, json.dumps(manifest, indent=1))
    return {s: mirror_split(src_root / s, dst_root / s, progress) for s in splits}


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(
        prog="python -m nope_pl mirror",
        description="Mirror a rendered dataset: each view flipped left-right, which is an exact "
        "view of the object's mirror image; poses, intrinsics, symmetry and mesh source follow.",
    )
    p.add_argument("source", type=Path, help="dataset root written by `render`")
    p.add_argument("out", type=Path, help="root of the mirrored dataset (resumed if present)")
    p.add_argument("--splits", type=lambda s: [x for x in s.split(",") if x], default=None,
                   help="comma-separated splits (default: every split of the source)")
    p.add_argument("--no-progress", action="store_false", dest="progress")
    args = p.parse_args(argv)
    written = mirror_dataset(args.source, args.out, args.splits, args.progress)  # errors: cli.main
    for split, n in written.items():
        print(f"{args.out / split}: {n} objects mirrored now")
    return 0
