"""Reading a BOP dataset folder (T-LESS, LM-O, YCB-V, ... or the project's own BOP scenes).

Layout (https://github.com/thodan/bop_toolkit/blob/master/docs/bop_datasets_format.md)::

    DIR/models/models_info.json          diameter, extent, symmetries per obj_id (mm)
    DIR/models/obj_000001.ply            the model of object 1 (mm)
    DIR/<split>/<scene_id:06d>/scene_gt.json        im_id -> [{cam_R_m2c, cam_t_m2c, obj_id}]
    DIR/<split>/<scene_id:06d>/scene_gt_info.json   im_id -> [{bbox_obj, bbox_visib, visib_fract, ...}]
    DIR/<split>/<scene_id:06d>/scene_camera.json    im_id -> {cam_K, depth_scale}
    DIR/<split>/<scene_id:06d>/rgb/<im_id:06d>.png|jpg, depth/<im_id:06d>.png,
                               mask_visib/<im_id:06d>_<gt_idx:06d>.png
    DIR/test_targets_bop19.json          [{scene_id, im_id, obj_id, inst_count}] (optional)

Units stay BOP's: millimetres; depth images hold ``depth_mm / depth_scale``. Every problem is
reported with the file it is in (:class:`BopFormatError`), nothing is skipped silently: a
target asking for more instances than the ground truth has is an error, and instances below
``min_visib_fract`` are counted in the returned ``skipped`` list.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nope_pl.errors import NopeError

__all__ = ["BopDataset", "BopFormatError", "BopTarget"]


class BopFormatError(NopeError):
    """A BOP folder that does not follow the format; the message names the file."""


@dataclass(frozen=True)
class BopTarget:
    """One annotated object instance in one image."""

    scene_id: int
    im_id: int
    obj_id: int
    gt_index: int  # position in scene_gt.json[im_id]: names the mask_visib file
    R: np.ndarray  # (3, 3) model -> camera
    t: np.ndarray  # (3,) mm
    K: np.ndarray  # (3, 3)
    depth_scale: float
    bbox_visib: tuple[int, int, int, int]  # x, y, w, h (BOP convention)
    visib_fract: float
    rgb_path: Path
    depth_path: Path | None
    mask_visib_path: Path | None

    @property
    def bbox_xyxy(self) -> tuple[int, int, int, int]:
        """The visible box as x_min, y_min, x_max, y_max (max exclusive), as ``pose --query-bbox``."""
        x, y, w, h = self.bbox_visib
        return x, y, x + w, y + h


def _read_json(path: Path):
    if not path.is_file():
        raise BopFormatError(f"{path}: missing (BOP format)")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise BopFormatError(f"{path}: not valid JSON ({e.msg}, line {e.lineno})") from e


class BopDataset:
    """A BOP dataset root; ``split`` is e.g. ``test``, ``test_primesense`` or ``train_pbr``."""

    def __init__(self, root: str | Path, split: str = "test") -> None:
        self.root = Path(root)
        self.split = split
        if not self.root.is_dir():
            raise BopFormatError(f"--dataset {self.root}: not a folder")
        self.split_dir = self.root / split
        if not self.split_dir.is_dir():
            have = sorted(p.name for p in self.root.iterdir() if p.is_dir() and p.name != "models")
            raise BopFormatError(f"--split {split}: no folder {self.split_dir} (splits here: {', '.join(have) or 'none'})")
        info_path = self.root / "models" / "models_info.json"
        self.models_info = {int(k): v for k, v in _read_json(info_path).items()}
        for obj_id, info in self.models_info.items():
            if "diameter" not in info:
                raise BopFormatError(f"{info_path}: object {obj_id} has no diameter")

    # ------------------------------------------------------------------ objects
    def model_path(self, obj_id: int) -> Path:
        path = self.root / "models" / f"obj_{obj_id:06d}.ply"
        if not path.is_file():
            raise BopFormatError(f"{path}: model of object {obj_id} missing")
        return path

    def symmetries(self, obj_id: int):
        """BOP symmetry transforms of an object (:func:`nope_pl.bop.metrics.symmetry_transforms`)."""
        from nope_pl.bop.metrics import symmetry_transforms

        return symmetry_transforms(self.models_info[obj_id])

    # ------------------------------------------------------------------ scenes
    def scene_ids(self) -> list[int]:
        return sorted(int(p.name) for p in self.split_dir.iterdir() if p.is_dir() and p.name.isdigit())

    def _scene(self, scene_id: int) -> tuple[dict, dict, dict, Path]:
        folder = self.split_dir / f"{scene_id:06d}"
        return (_read_json(folder / "scene_gt.json"), _read_json(folder / "scene_gt_info.json"),
                _read_json(folder / "scene_camera.json"), folder)

    def _image_path(self, folder: Path, im_id: int) -> Path:
        for sub, ext in (("rgb", ".png"), ("rgb", ".jpg"), ("gray", ".tif"), ("gray", ".png")):
            path = folder / sub / f"{im_id:06d}{ext}"
            if path.is_file():
                return path
        raise BopFormatError(f"{folder / 'rgb' / f'{im_id:06d}.png'}: image missing (nor .jpg / gray/)")

    def targets(
        self,
        targets_file: str | Path | None = None,
        obj_ids: list[int] | None = None,
        min_visib_fract: float = 0.0,
    ) -> tuple[list[BopTarget], list[BopTarget]]:
        """(targets, skipped): every annotated instance, or those a BOP targets file names.

        A targets entry ``{scene_id, im_id, obj_id, inst_count}`` takes that many instances of
        the object in the image (all of them in BOP's lists). Instances with ``visib_fract``
        below ``min_visib_fract`` go to ``skipped`` (the paper: 0.1).
        """
        wanted: dict[tuple[int, int], dict[int, int]] | None = None
        if targets_file is not None:
            wanted = {}
            path = Path(targets_file)
            for i, entry in enumerate(_read_json(path)):
                try:
                    key = (int(entry["scene_id"]), int(entry["im_id"]))
                    wanted.setdefault(key, {})[int(entry["obj_id"])] = int(entry.get("inst_count", 1))
                except (KeyError, TypeError, ValueError) as e:
                    raise BopFormatError(f"{path}: entry {i} needs scene_id, im_id, obj_id ({e})") from e
            scenes = sorted({s for s, _ in wanted})
        else:
            scenes = self.scene_ids()
        out: list[BopTarget] = []
        skipped: list[BopTarget] = []
        for scene_id in scenes:
            gt, gt_info, cams, folder = self._scene(scene_id)
            ims = sorted(int(k) for k in gt) if wanted is None else sorted(i for s, i in wanted if s == scene_id)
            for im_id in ims:
                key = str(im_id)
                if key not in gt or key not in gt_info or key not in cams:
                    missing = [n for n, d in (("scene_gt", gt), ("scene_gt_info", gt_info), ("scene_camera", cams)) if key not in d]
                    raise BopFormatError(f"{folder}: image {im_id} missing from {', '.join(missing)}.json")
                cam = cams[key]
                K = np.asarray(cam["cam_K"], float).reshape(3, 3)
                counts: dict[int, int] = {}
                for gt_index, (inst, info) in enumerate(zip(gt[key], gt_info[key], strict=True)):
                    obj_id = int(inst["obj_id"])
                    if obj_ids is not None and obj_id not in obj_ids:
                        continue
                    if wanted is not None and obj_id not in wanted[(scene_id, im_id)]:
                        continue
                    counts[obj_id] = counts.get(obj_id, 0) + 1
                    mask = folder / "mask_visib" / f"{im_id:06d}_{gt_index:06d}.png"
                    depth = folder / "depth" / f"{im_id:06d}.png"
                    target = BopTarget(
                        scene_id=scene_id, im_id=im_id, obj_id=obj_id, gt_index=gt_index,
                        R=np.asarray(inst["cam_R_m2c"], float).reshape(3, 3),
                        t=np.asarray(inst["cam_t_m2c"], float).reshape(3),
                        K=K, depth_scale=float(cam.get("depth_scale", 1.0)),
                        bbox_visib=tuple(int(v) for v in info["bbox_visib"]),
                        visib_fract=float(info.get("visib_fract", 1.0)),
                        rgb_path=self._image_path(folder, im_id),
                        depth_path=depth if depth.is_file() else None,
                        mask_visib_path=mask if mask.is_file() else None,
                    )
                    (out if target.visib_fract >= min_visib_fract else skipped).append(target)
                if wanted is not None:
                    for obj_id, n in wanted[(scene_id, im_id)].items():
                        if counts.get(obj_id, 0) < n:
                            raise BopFormatError(
                                f"{targets_file}: scene {scene_id} image {im_id} asks for {n} "
                                f"instance(s) of object {obj_id}, {folder / 'scene_gt.json'} has "
                                f"{counts.get(obj_id, 0)}")
        return out, skipped

    def depth_mm(self, target: BopTarget) -> np.ndarray:
        """The test image's depth in mm (0 where unknown)."""
        import cv2

        if target.depth_path is None:
            raise BopFormatError(f"{self.split_dir / f'{target.scene_id:06d}' / 'depth'}: depth of image {target.im_id} missing (VSD needs it)")
        depth = cv2.imread(str(target.depth_path), cv2.IMREAD_UNCHANGED)
        if depth is None:
            raise BopFormatError(f"{target.depth_path}: not a readable depth image")
        return depth.astype(np.float64) * target.depth_scale
