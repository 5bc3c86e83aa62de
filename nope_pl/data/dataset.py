"""Readers for the on-disk dataset layout (docs/dataset_format.md) and the pair datasets.

Views of one object are numbered 0..9: 0-4 are the ``*_ref.png`` views, 5-9 the ``*_query.png``
views (``poses.npz`` arrays ``ref`` and ``query``). Training pairs are drawn among all ten
views in both directions; evaluation pairs follow the paper's protocol: each of the 5
reference views against each of the 5 query views.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset

from nope_pl.data.batch import SYMMETRY_KIND_CODES, PairBatch
from nope_pl.data.format import (  # noqa: F401  (re-exported: the reader's names)
    METADATA_NAME,
    POSES_NAME,
    VIEWS_PER_KIND,
    object_dir,
    view_image_path,
)
from nope_pl.errors import NopeError
from nope_pl.geometry import Symmetry, pose_problem, relative_rotation

__all__ = [
    "METADATA_NAME",
    "VIEWS_PER_KIND",
    "DatasetError",
    "ObjectRecord",
    "SplitIndex",
    "read_split",
    "split_exists",
    "load_rgba",
    "rgba_to_tensors",
    "view_image_path",
    "TrainPairDataset",
    "EvalPairDataset",
]



class DatasetError(NopeError):
    """A dataset on disk is missing, incomplete or malformed (the message names the file)."""


@dataclass(frozen=True)
class ObjectRecord:
    idx: int  # position in the split's metadata list == image folder number
    category: str  # ShapeNet synset id
    category_name: str
    obj_id: str
    diameter: float
    symmetry: Symmetry
    raw: dict  # the full metadata entry (e.g. mesh_source)


@dataclass
class SplitIndex:
    """Everything about one split except the pixels: records, poses, intrinsics."""

    root: Path  # <dataset root>/<split>
    name: str
    records: list[ObjectRecord]
    T_cam_obj: torch.Tensor  # (O, 10, 4, 4) float64, views 0-4 ref, 5-9 query
    K: torch.Tensor | None  # (O, 3, 3) or None when poses.npz carries no intrinsics

    @property
    def category_names(self) -> list[str]:
        """Category names in order of first appearance."""
        return list(dict.fromkeys(r.category_name for r in self.records))

    def __len__(self) -> int:
        return len(self.records)


def split_exists(root: str | Path, split: str) -> bool:
    return (Path(root) / split / METADATA_NAME).is_file()


def read_split(root: str | Path, split: str) -> SplitIndex:
    """Read ``<root>/<split>/metaData_shapeNet.json`` and every object's ``poses.npz``."""
    split_root = Path(root) / split
    meta_path = split_root / METADATA_NAME
    if not meta_path.is_file():
        raise DatasetError(
            f"{meta_path}: metadata file not found (expected the layout of docs/dataset_format.md;"
            f" render one with `python -m nope_pl render --out {root}`)"
        )
    try:
        entries = json.loads(meta_path.read_text())
    except json.JSONDecodeError as e:
        raise DatasetError(f"{meta_path}: not valid JSON ({e})") from e
    if not isinstance(entries, list) or not entries:
        raise DatasetError(f"{meta_path}: expected a non-empty list of object records")
    records, poses, intrinsics = [], [], []
    for idx, entry in enumerate(entries):
        missing = [k for k in ("category", "category_name", "obj_id") if k not in entry]
        if missing:
            raise DatasetError(f"{meta_path}: record {idx} lacks field(s) {missing}")
        try:
            symmetry = Symmetry.from_dict(entry.get("symmetry"))
        except (KeyError, TypeError, ValueError) as e:
            raise DatasetError(f"{meta_path}: record {idx} has a bad symmetry ({e})") from e
        records.append(
            ObjectRecord(
                idx=idx,
                category=str(entry["category"]),
                category_name=str(entry["category_name"]),
                obj_id=str(entry["obj_id"]),
                diameter=float(entry.get("diameter", 1.0)),
                symmetry=symmetry,
                raw=entry,
            )
        )
        pose_path = object_dir(split_root, idx) / POSES_NAME
        if not pose_path.is_file():
            raise DatasetError(f"{pose_path}: missing (object {entry['obj_id']!r}, record {idx})")
        with np.load(pose_path) as npz:
            for key in ("ref", "query"):
                if key not in npz or npz[key].shape != (VIEWS_PER_KIND, 4, 4):
                    shape = npz[key].shape if key in npz else "absent"
                    raise DatasetError(
                        f"{pose_path}: array {key!r} must have shape (5, 4, 4), got {shape}"
                    )
            T = np.concatenate([npz["ref"], npz["query"]]).astype(np.float64)
            for v, T_v in enumerate(T):
                problem = pose_problem(T_v)  # the rule of `pose --ref-pose`
                if problem is not None:
                    kind, view = ("ref", v) if v < VIEWS_PER_KIND else ("query", v - VIEWS_PER_KIND)
                    raise DatasetError(f"{pose_path}: {kind}[{view}] (T_cam_obj) {problem}")
            poses.append(T)
            K_obj = npz["K"].astype(np.float64) if "K" in npz else None
            if K_obj is not None and not np.isfinite(K_obj).all():
                raise DatasetError(f"{pose_path}: array 'K' has non-finite entries (NaN or inf)")
            intrinsics.append(K_obj)
    K = None if any(k is None for k in intrinsics) else torch.as_tensor(np.stack(intrinsics))
    return SplitIndex(split_root, split, records, torch.as_tensor(np.stack(poses)), K)


def load_rgba(path: str | Path, image_size: int | None = None) -> np.ndarray:
    """Read a PNG as (H, W, 4) uint8 RGBA, optionally resized to a square ``image_size``.

    Images without alpha get a mask from non-black pixels (renders on a black background).
    """
    path = Path(path)
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise DatasetError(f"{path}: missing or not a readable image")
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if image.shape[2] == 3:
        alpha = (image.max(axis=2) > 0).astype(np.uint8) * 255
        image = np.dstack([image, alpha])
    rgba = cv2.cvtColor(image, cv2.COLOR_BGRA2RGBA)
    if rgba.dtype != np.uint8:
        rgba = (rgba / np.iinfo(rgba.dtype).max * 255).round().astype(np.uint8)
    if image_size is not None and rgba.shape[:2] != (image_size, image_size):
        interp = cv2.INTER_AREA if rgba.shape[0] > image_size else cv2.INTER_LINEAR
        rgba = cv2.resize(rgba, (image_size, image_size), interpolation=interp)
    return rgba


def rgba_to_tensors(rgba: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    """(H, W, 4) uint8 -> RGB (3, H, W) in [0, 1] composited over black, mask (1, H, W) {0, 1}."""
    t = torch.from_numpy(np.ascontiguousarray(rgba)).permute(2, 0, 1).float() / 255.0
    alpha = t[3:4]
    return t[:3] * alpha, (alpha > 0.5).float()


class _PairDataset(Dataset, ABC):
    """Shared machinery: (object, ref view, query view) -> PairBatch record."""

    def __init__(
        self,
        split: SplitIndex,
        category_names: list[str],
        image_size: int | None = None,
        serve_images: bool = True,
        latents: torch.Tensor | None = None,
        objects: Sequence[int] | None = None,
        query_images: bool = True,
        mirror_latents: torch.Tensor | None = None,
    ) -> None:
        self.split = split
        self.category_names = list(category_names)
        unknown = set(split.category_names) - set(self.category_names)
        if unknown:
            raise DatasetError(f"{split.root}: categories {sorted(unknown)} not in {category_names}")
        self.image_size = image_size
        self.serve_images = serve_images
        # with served images, False reads the reference's only (the query's latent serves)
        if not query_images and latents is None:
            raise ValueError("query_images=False needs the query latents (latents=...)")
        self.query_images = query_images
        self.latents = latents  # (O, 10, c, h, w) or None
        self.mirror_latents = mirror_latents  # the same of the views flipped left-right, or None
        # positions in the split of the objects whose pairs this dataset holds (default: all)
        self.objects = (torch.arange(len(split)) if objects is None
                        else torch.as_tensor(list(objects), dtype=torch.long))
        self._pairs = self._make_pairs()  # (P, 3) long: object, ref view, query view

    @abstractmethod
    def _make_pairs(self) -> torch.Tensor:
        """(P, 3) long rows (object, ref view, query view): the pair protocol."""

    def __len__(self) -> int:
        return len(self._pairs)

    def _image(self, obj: int, view: int) -> tuple[torch.Tensor, torch.Tensor]:
        path = view_image_path(self.split.root, self.split.records[obj].idx, view)
        return rgba_to_tensors(load_rgba(path, self.image_size))

    def __getitem__(self, i: int) -> PairBatch:
        obj, v_ref, v_query = (int(x) for x in self._pairs[i])
        record = self.split.records[obj]
        R_ref = self.split.T_cam_obj[obj, v_ref, :3, :3].float()
        R_query = self.split.T_cam_obj[obj, v_query, :3, :3].float()
        ref_image = ref_mask = query_image = query_mask = None
        if self.serve_images:
            ref_image, ref_mask = self._image(obj, v_ref)
            if self.query_images:
                query_image, query_mask = self._image(obj, v_query)
        sym = record.symmetry
        return PairBatch(
            ref_image=ref_image,
            query_image=query_image,
            ref_mask=ref_mask,
            query_mask=query_mask,
            R_ref=R_ref,
            R_query=R_query,
            R_query_ref=relative_rotation(R_query, R_ref),
            category_idx=torch.tensor(self.category_names.index(record.category_name)),
            object_idx=torch.tensor(obj),
            view_idx=torch.tensor([v_ref, v_query]),
            symmetry_kind=torch.tensor(SYMMETRY_KIND_CODES[sym.kind]),
            symmetry_axis=torch.tensor(sym.axis, dtype=torch.float32),
            symmetry_order=torch.tensor(sym.order),
            ref_latent=None if self.latents is None else self.latents[obj, v_ref].float(),
            query_latent=None if self.latents is None else self.latents[obj, v_query].float(),
            ref_latent_mirror=(None if self.mirror_latents is None
                               else self.mirror_latents[obj, v_ref].float()),
            query_latent_mirror=(None if self.mirror_latents is None
                                 else self.mirror_latents[obj, v_query].float()),
        )


def check_hard_pairs(min_deg: float | None, repeat: int, prefix: str = "") -> None:
    """ValueError naming ``prefix + option`` for a bad hard-pair setting (see TrainPairDataset)."""
    if min_deg is not None and not 0 <= min_deg <= 180:
        raise ValueError(f"{prefix}hard_pair_min_deg {min_deg}: an angle in [0, 180] degrees")
    if repeat < 1:
        raise ValueError(f"{prefix}hard_pair_repeat {repeat}: at least 1")


#: which views of a training pair augmentation changes (``PairDataModule.augment_sides``,
#: ``TrainPairDataset.copy_sides``)
AUGMENT_SIDES = ("both", "reference")


def copy_choice(pair: int, side: int, copies: int) -> int:
    """Which latent pair ``pair``'s ``side`` (0 reference, 1 query) is served: 0 the clean one,
    1..``copies`` an augmented copy; uniform over the ``copies + 1``, fixed per pair (a
    splitmix64 hash of its index: no random state, so a resumed run serves the same)."""
    mask = (1 << 64) - 1
    x = (2 * pair + side + 0x9E3779B97F4A7C15) & mask
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & mask
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & mask
    return (x ^ (x >> 31)) % (copies + 1)


class TrainPairDataset(_PairDataset):
    """All ordered pairs of distinct views of each object (both directions): 90 per object.

    ``hard_pair_min_deg`` over-samples hard pairs: every pair whose relative rotation is at
    least that many degrees appears ``hard_pair_repeat`` times (None: every pair once).
    ``latent_copies``: K augmented copies of ``latents`` (each (O, 10, c, h, w)); the sides
    ``copy_sides`` names (``both`` or ``reference``) of pair ``i`` are served the latent
    :func:`copy_choice` picks among the clean one and the K copies.
    """

    def __init__(self, *args, hard_pair_min_deg: float | None = None, hard_pair_repeat: int = 2,
                 latent_copies: Sequence[torch.Tensor] | None = None, copy_sides: str = "both",
                 **kwargs) -> None:
        check_hard_pairs(hard_pair_min_deg, hard_pair_repeat)
        self.hard_pair_min_deg, self.hard_pair_repeat = hard_pair_min_deg, int(hard_pair_repeat)
        super().__init__(*args, **kwargs)
        self.latent_copies = list(latent_copies or [])
        if self.latent_copies and self.latents is None:
            raise ValueError("latent_copies are copies of the latents: give latents=... too")
        for copy in self.latent_copies:
            if copy.shape != self.latents.shape:
                raise ValueError(f"latent copy of shape {tuple(copy.shape)}, the latents are "
                                 f"{tuple(self.latents.shape)}")
        if copy_sides not in AUGMENT_SIDES:
            raise ValueError(f"copy_sides {copy_sides!r}: one of {', '.join(AUGMENT_SIDES)}")
        self.copy_sides = copy_sides

    def __getitem__(self, i: int) -> PairBatch:
        item = super().__getitem__(i)
        if not self.latent_copies:
            return item
        obj, v_ref, v_query = (int(x) for x in self._pairs[i])
        stores = [self.latents, *self.latent_copies]
        item.ref_latent_mirror = item.query_latent_mirror = None  # of the clean views only
        item.ref_latent = stores[copy_choice(i, 0, len(self.latent_copies))][obj, v_ref].float()
        if self.copy_sides == "both":
            item.query_latent = stores[copy_choice(i, 1, len(self.latent_copies))][obj, v_query].float()
        return item

    def _make_pairs(self) -> torch.Tensor:
        n_views = 2 * VIEWS_PER_KIND
        v_a, v_b = torch.meshgrid(torch.arange(n_views), torch.arange(n_views), indexing="ij")
        keep = v_a != v_b
        views = torch.stack([v_a[keep], v_b[keep]], dim=1)  # (90, 2)
        objects = self.objects.repeat_interleave(len(views))
        pairs = torch.cat([objects[:, None], views.repeat(len(self.objects), 1)], dim=1)
        if self.hard_pair_min_deg is None or self.hard_pair_repeat == 1 or not len(pairs):
            return pairs
        from nope_pl.metrics.functional import geodesic_error_deg

        R = self.split.T_cam_obj[:, :, :3, :3]
        angle = geodesic_error_deg(R[pairs[:, 0], pairs[:, 2]], R[pairs[:, 0], pairs[:, 1]])
        times = torch.where(angle >= self.hard_pair_min_deg, self.hard_pair_repeat, 1)
        return pairs.repeat_interleave(times, dim=0)  # a repeated pair stays next to itself


class EvalPairDataset(_PairDataset):
    """The paper's protocol: 5 reference views x 5 query views per object, grouped by object
    then reference, so consecutive pairs share a reference (template banks are reused)."""

    def _make_pairs(self) -> torch.Tensor:
        v_ref, v_query = torch.meshgrid(
            torch.arange(VIEWS_PER_KIND), torch.arange(VIEWS_PER_KIND, 2 * VIEWS_PER_KIND),
            indexing="ij",
        )
        views = torch.stack([v_ref.flatten(), v_query.flatten()], dim=1)  # (25, 2)
        objects = self.objects.repeat_interleave(len(views))
        return torch.cat([objects[:, None], views.repeat(len(self.objects), 1)], dim=1)
