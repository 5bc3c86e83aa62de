"""NOPE and CAD templates on a BOP dataset, scored with the BOP errors (the paper's T-LESS
protocol): ``python -m nope_pl bop eval``.

Per target instance (visible >= 10 % by default):

1. **Query**: the test image cropped around the instance's box (the ground-truth visible box,
   as the paper; or the box of a given BOP detections file, the detection that overlaps the
   instance most, IoU >= 0.1, else the instance counts as missed: wrong under every error),
   prepared like every ``pose`` input; optionally cut out with the true visible mask.
2. **Rotation**, by each mode:
   - ``nope``: ONE reference per object, the model rendered at a fixed viewpoint
     (elevation ``ref_elevation_deg``, azimuth 0, known pose): NOPE predicts the templates from
     it (benchmark templates) and matches the query; ``R = R_query_ref @ R_ref``;
   - ``cad``: the templates are encoded renders of the model (CAD templates);
   - ``prior``: the reference's rotation itself, whatever the image (a no-image baseline).
   The templates are look-at cameras, so the crop acts as a camera turned towards the object;
   the rotation that turns that camera's axis onto the box centre's ray (through ``K``) takes
   the estimate into the test camera.
3. **Translation**: from the ground truth (the paper's protocol, the public code's
   ``use_gt_translation=True``), and estimated from the box and ``K``: depth
   ``z = f * diameter / longer box side``, the box centre back-projected at that depth.
4. **Errors**: VSD (model depth rendered at both poses against the test depth; delta 15 mm,
   tau 20 mm, correct below 0.3, the paper's T-LESS setting), MSSD and MSPD with their BOP 2019
   average recalls (thresholds 0.05-0.5 x diameter, 5-50 px x width/640), and the rotation's
   geodesic error under the object's symmetries (Acc30).

Writes the estimates in the BOP results format (``scene_id,im_id,obj_id,score,R,t,time``) per
mode and translation, and ``results.json`` / ``results.md`` (recalls per object and their mean).
"""

from __future__ import annotations

import csv
import math
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from nope_pl.atomic import atomic_path, atomic_write_json, atomic_write_text
from nope_pl.bop.dataset import BopDataset, BopTarget
from nope_pl.bop.metrics import mspd, mssd, symmetry_transforms, vsd
from nope_pl.progress import progress_iter
from nope_pl.retrieval.two_way import DEFAULT_MIRROR_PAIR, DEFAULT_TWO_WAY

__all__ = ["BopEvalOptions", "evaluate_bop", "pose_errors", "ray_alignment", "read_detections", "translation_from_box"]

MODES = ("nope", "cad", "prior")
#: BOP 2019 thresholds: MSSD as fractions of the diameter, MSPD in px for a 640 px wide image
MSSD_THRESHOLDS = tuple(0.05 * i for i in range(1, 11))
MSPD_THRESHOLDS_PX = tuple(5.0 * i for i in range(1, 11))
#: the paper's VSD setting (T-LESS): delta, tau (mm), correct below this error
VSD_DELTA_MM, VSD_TAU_MM, VSD_CORRECT = 15.0, 20.0, 0.3


@dataclass
class BopEvalOptions:
    ckpt: str = "nope_protocol"  # a NOPE checkpoint or a shipped model (the encoder of CAD mode too)
    modes: tuple[str, ...] = MODES
    min_visib_fract: float = 0.1
    obj_ids: list[int] | None = None
    max_targets: int | None = None
    query_mask: str = "box"  # box (the paper) | visib (the ground-truth visible mask)
    ref_elevation_deg: float = 30.0
    template_level: int = 2
    two_way: int = DEFAULT_TWO_WAY  # NOPE: the forward top-K re-scored backwards (0: forward alone)
    mirror_pair: bool = DEFAULT_MIRROR_PAIR  # NOPE: those also read on the pair flipped left-right
    device: str = "cpu"
    model_points: int = 1000  # model vertices sampled for MSSD / MSPD
    detections: str | None = None  # BOP detections JSON: crop from these boxes, not the truth's

    def __post_init__(self) -> None:
        unknown = sorted(set(self.modes) - set(MODES))
        if unknown or not self.modes:
            raise ValueError(f"modes: unknown or none {unknown or list(self.modes)}; one or more of {', '.join(MODES)}")
        if self.query_mask not in ("box", "visib"):
            raise ValueError(f"query_mask {self.query_mask!r}: box or visib")


def ray_alignment(K: np.ndarray, uv: tuple[float, float]) -> np.ndarray:
    """(3, 3) rotation taking the optical axis (0, 0, 1) onto the ray through pixel ``uv``:
    a look-at camera centred on the object, turned into the real camera (minimal rotation)."""
    d = np.linalg.solve(np.asarray(K, float), np.array([uv[0], uv[1], 1.0]))
    d /= np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d)
    s, c = np.linalg.norm(axis), float(z @ d)
    if s < 1e-12:
        return np.eye(3)
    return cv2.Rodrigues(axis / s * math.atan2(s, c))[0]


def translation_from_box(K: np.ndarray, bbox_xywh: tuple[int, int, int, int], diameter_mm: float) -> np.ndarray:
    """(3,) mm: depth from the box's longer side against the model's diameter (exact for a
    sphere; an object's longest extent seen side-on), then the box centre back-projected at
    that depth. A projective estimate: no depth image used."""
    x, y, w, h = bbox_xywh
    f = float(np.sqrt(K[0, 0] * K[1, 1]))
    z = f * diameter_mm / max(1.0, float(max(w, h)))
    uv1 = np.array([x + w / 2.0, y + h / 2.0, 1.0])
    return z * np.linalg.solve(np.asarray(K, float), uv1)


def _iou(a: tuple, b: tuple) -> float:
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    w = max(0.0, min(ax + aw, bx + bw) - max(ax, bx))
    h = max(0.0, min(ay + ah, by + bh) - max(ay, by))
    union = aw * ah + bw * bh - w * h
    return w * h / union if union > 0 else 0.0


def read_detections(path: str | Path) -> dict[tuple[int, int, int], list[tuple[tuple, float]]]:
    """A BOP detections file (JSON list of ``{scene_id, image_id, category_id, bbox: [x, y, w,
    h], score, ...}``, the BOP 2023 default-detections format) -> (scene, image, object) ->
    [(box, score)]."""
    from nope_pl.bop.dataset import BopFormatError, _read_json

    out: dict[tuple[int, int, int], list[tuple[tuple, float]]] = {}
    for i, d in enumerate(_read_json(Path(path))):
        try:
            key = (int(d["scene_id"]), int(d["image_id"]), int(d["category_id"]))
            box = tuple(float(v) for v in d["bbox"])
            if len(box) != 4 or box[2] <= 0 or box[3] <= 0:
                raise ValueError(f"bbox {d['bbox']} is not [x, y, w, h] with w, h > 0")
            out.setdefault(key, []).append((box, float(d.get("score", 1.0))))
        except (KeyError, TypeError, ValueError) as e:
            raise BopFormatError(f"{path}: detection {i}: {e}") from e
    return out


#: a detection belongs to a ground-truth instance when their boxes overlap at least this much
MIN_DETECTION_IOU = 0.1


def _rotation_error_deg(R_est: np.ndarray, R_gt: np.ndarray, symmetries) -> float:
    best = 180.0
    for Rs, _ in symmetries:
        M = R_est.T @ (R_gt @ Rs)
        best = min(best, math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(M) - 1) / 2)))))
    return best


class _Objects:
    """Per object: the normalised mesh (templates, reference), model points, symmetries."""

    def __init__(self, dataset: BopDataset, options: BopEvalOptions) -> None:
        self.dataset, self.options = dataset, options
        self._cache: dict[int, dict] = {}

    def get(self, obj_id: int) -> dict:
        if obj_id not in self._cache:
            import trimesh

            from nope_pl.inference.cad import load_mesh

            path = self.dataset.model_path(obj_id)
            model_mm = trimesh.load(path, process=False)
            v = np.asarray(model_mm.vertices, dtype=np.float64)
            rng = np.random.default_rng(obj_id)
            points = v if len(v) <= self.options.model_points else v[rng.choice(len(v), self.options.model_points, replace=False)]
            info = self.dataset.models_info[obj_id]
            self._cache[obj_id] = {
                "mesh": load_mesh(path, name=f"model of object {obj_id}"),
                "model_mm": model_mm, "points": points, "diameter": float(info["diameter"]),
                "symmetries": symmetry_transforms(info),
            }
        return self._cache[obj_id]


def pose_errors(R_est, t_est, target: BopTarget, obj: dict, renderer, depth_test, depth_gt=None) -> dict:
    """The errors of one estimate (R (3, 3), t (3,) mm) against a target: VSD (the paper's
    setting), MSSD (mm), MSPD (px), the rotation's geodesic error under the symmetries (deg)
    and the translation error (mm). ``obj``: ``model_mm`` (mesh), ``points``, ``diameter``,
    ``symmetries``; ``renderer`` renders depth in mm at the test image's size."""
    if depth_gt is None:
        depth_gt = _model_depth(renderer, obj["model_mm"], target.R, target.t, target.K)
    est, gt = (np.asarray(R_est, float), np.asarray(t_est, float)), (target.R, target.t)
    return {
        "rot_err_deg": _rotation_error_deg(est[0], target.R, obj["symmetries"]),
        "vsd": vsd(_model_depth(renderer, obj["model_mm"], *est, target.K), depth_gt, depth_test,
                   VSD_DELTA_MM, (VSD_TAU_MM,))[0],
        "mssd_mm": mssd(est, gt, obj["points"], obj["symmetries"]),
        "mspd_px": mspd(est, gt, obj["points"], target.K, obj["symmetries"]),
        "diameter": obj["diameter"],
        "t_err_mm": float(np.linalg.norm(est[1] - target.t)),
    }


def _model_depth(renderer, model_mm, R: np.ndarray, t: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(H, W) mm: the model rendered at pose (R, t), 0 where it is not."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return renderer.render(model_mm, T, K, compute_depth=True).depth.astype(np.float64)


def _reference_rotation(elevation_deg: float) -> torch.Tensor:
    from nope_pl.geometry import camera_position_from_spherical, look_at

    position = camera_position_from_spherical(torch.tensor(0.0, dtype=torch.float64),
                                              torch.tensor(math.radians(90.0 - elevation_deg), dtype=torch.float64), 2.0)
    return look_at(position)[:3, :3].float()


def evaluate_bop(
    dataset: BopDataset, out_dir: str | Path, options: BopEvalOptions | None = None,
    targets_file: str | Path | None = None, progress: bool = True,
) -> dict:
    """Run every mode on the targets of ``dataset``; write the BOP CSVs and the tables."""
    from nope_pl.inference.cad import CadPoseEstimator, render_at_rotation
    from nope_pl.inference.images import InputWarning, prepare_image, read_image
    from nope_pl.inference.nope import NopePoseEstimator
    from nope_pl.render.renderer import Renderer

    options = options or BopEvalOptions()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    targets, skipped = dataset.targets(targets_file, options.obj_ids, options.min_visib_fract)
    if options.max_targets is not None:
        targets = targets[: options.max_targets]
    if not targets:
        raise ValueError(f"{dataset.root}: no targets (objects {options.obj_ids}, visible >= {options.min_visib_fract})")
    nope = NopePoseEstimator.from_checkpoint(options.ckpt, device=options.device, level=options.template_level, k=1,
                                             two_way=options.two_way, mirror_pair=options.mirror_pair,
                                             names={"ckpt_path": "ckpt"})
    size = nope.image_size
    objects = _Objects(dataset, options)
    R_ref = _reference_rotation(options.ref_elevation_deg)
    banks, cads = {}, {}
    rows: list[dict] = []
    small = 0  # queries prepare_image warned about (an object under 16 px, ...)
    renderers: dict[tuple[int, int], Renderer] = {}
    iterator = progress_iter(targets, desc="bop eval", unit="target") if progress else targets
    detections = read_detections(options.detections) if options.detections else None
    missed = 0
    for target in iterator:
        obj = objects.get(target.obj_id)
        box = target.bbox_visib
        if detections is not None:  # the detection of this instance: the best overlap with it
            candidates = detections.get((target.scene_id, target.im_id, target.obj_id), [])
            best = max(candidates, key=lambda c: _iou(c[0], target.bbox_visib), default=None)
            if best is None or _iou(best[0], target.bbox_visib) < MIN_DETECTION_IOU:
                missed += 1
                rows += _missed_rows(target, obj, options.modes)
                continue
            box = best[0]
        rgb = read_image(target.rgb_path, "rgb")
        mask = None
        if options.query_mask == "visib":
            mask = cv2.imread(str(target.mask_visib_path), cv2.IMREAD_GRAYSCALE) if target.mask_visib_path else None
            if mask is None:
                raise ValueError(f"{target.rgb_path}: --query-mask visib, but no mask_visib file for instance {target.gt_index}")
        with warnings.catch_warnings(record=True) as caught:  # small crops: counted, not printed
            warnings.simplefilter("always", InputWarning)
            x, y, w, h = box
            query = prepare_image(rgb, size, mask=mask, bbox=(x, y, x + w, y + h), name=str(target.rgb_path))
        small += any(issubclass(w.category, InputWarning) for w in caught)
        R_fix = ray_alignment(target.K, (x + w / 2.0, y + h / 2.0))
        estimates: dict[str, tuple[np.ndarray, float, float]] = {}  # mode -> R, score, seconds
        if "nope" in options.modes:
            start = time.perf_counter()
            if target.obj_id not in banks:
                banks[target.obj_id] = nope.reference_bank(render_at_rotation(obj["mesh"], R_ref, size), R_ref=R_ref)
            result = nope.match(banks[target.obj_id], query)
            R_virtual = (result.R_query_ref @ R_ref).double().numpy()
            estimates["nope"] = (R_fix @ R_virtual, float(result.prob[result.pred_idx]), time.perf_counter() - start)
        if "cad" in options.modes:
            start = time.perf_counter()
            if target.obj_id not in cads:
                cads[target.obj_id] = CadPoseEstimator(nope.model.encoder, obj["mesh"], size,
                                                       level=options.template_level, k=1, device=options.device)
            result = cads[target.obj_id].estimate(query)
            estimates["cad"] = (R_fix @ result.R_query.double().numpy(), float(result.prob[result.pred_idx]),
                                time.perf_counter() - start)
        if "prior" in options.modes:
            estimates["prior"] = (R_fix @ R_ref.double().numpy(), 1.0, 0.0)
        key = (rgb.shape[1], rgb.shape[0])
        if key not in renderers:
            renderers[key] = Renderer((rgb.shape[1], rgb.shape[0]), supersample=1, near=10.0, far=100_000.0)
        renderer = renderers[key]
        depth_test = dataset.depth_mm(target)

        depth_gt = _model_depth(renderer, obj["model_mm"], target.R, target.t, target.K)
        t_box = translation_from_box(target.K, box, obj["diameter"])
        for mode, (R_est, score, seconds) in estimates.items():
            for t_name, t_est in (("gt", target.t), ("box", t_box)):
                rows.append({
                    "mode": mode, "translation": t_name, "scene_id": target.scene_id, "im_id": target.im_id,
                    "obj_id": target.obj_id, "score": score, "time": seconds,
                    "R": R_est, "t": np.asarray(t_est, float), "width": rgb.shape[1],
                    **pose_errors(R_est, t_est, target, obj, renderer, depth_test, depth_gt),
                })
    for r in renderers.values():
        r.release()
    summary = _summarise(rows, options, dataset, len(targets), len(skipped))
    summary["queries_with_input_warnings"] = small
    summary["missed_detections"] = missed if detections is not None else None
    _write(out, rows, summary, dataset)
    return summary


def _missed_rows(target: BopTarget, obj: dict, modes) -> list[dict]:
    """A target without a detection: no estimate, wrong under every error."""
    width = cv2.imread(str(target.rgb_path), cv2.IMREAD_UNCHANGED).shape[1]  # MSPD's scale
    return [{"mode": mode, "translation": t_name, "scene_id": target.scene_id, "im_id": target.im_id,
             "obj_id": target.obj_id, "score": 0.0, "time": 0.0, "R": None, "t": None, "width": width,
             "rot_err_deg": 180.0, "vsd": 1.0, "mssd_mm": math.inf, "mspd_px": math.inf,
             "diameter": obj["diameter"], "t_err_mm": None}
            for mode in modes for t_name in ("gt", "box")]


def _recalls(rows: list[dict]) -> dict:
    if not rows:
        return {}
    vsd_ok = np.mean([r["vsd"] < VSD_CORRECT for r in rows])
    ar_mssd = np.mean([np.mean([r["mssd_mm"] < th * r["diameter"] for th in MSSD_THRESHOLDS]) for r in rows])
    ar_mspd = np.mean([np.mean([r["mspd_px"] < th * r["width"] / 640 for th in MSPD_THRESHOLDS_PX]) for r in rows])
    rot = np.array([r["rot_err_deg"] for r in rows])
    return {"n": len(rows), "vsd_recall": 100 * float(vsd_ok), "ar_mssd": 100 * float(ar_mssd),
            "ar_mspd": 100 * float(ar_mspd), "acc30": 100 * float((rot <= 30).mean()),
            "rot_median_deg": float(np.median(rot)),
            "t_err_median_mm": _median_or_none([r["t_err_mm"] for r in rows if r["t_err_mm"] is not None])}


def _median_or_none(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def _summarise(rows, options, dataset, n_targets, n_skipped) -> dict:
    table = {}
    for mode in options.modes:
        for t_name in ("gt", "box"):
            sel = [r for r in rows if r["mode"] == mode and r["translation"] == t_name]
            per_obj = {int(o): _recalls([r for r in sel if r["obj_id"] == o]) for o in sorted({r["obj_id"] for r in sel})}
            # the mean over objects (BOP averages per object first)
            keys = ("vsd_recall", "ar_mssd", "ar_mspd", "acc30")
            mean = {k: float(np.mean([v[k] for v in per_obj.values()])) for k in keys}
            table[f"{mode}/t_{t_name}"] = {"objects": per_obj, "mean": mean, "pooled": _recalls(sel)}
    return {"dataset": str(dataset.root), "split": dataset.split, "targets": n_targets,
            "skipped_below_visib": n_skipped, "options": asdict(options), "table": table}


def _write(out: Path, rows: list[dict], summary: dict, dataset: BopDataset) -> None:
    name = f"{dataset.root.name}-{dataset.split}"
    for key in summary["table"]:
        mode, t_name = key.split("/")
        path = out / f"{mode}-{t_name.replace('_', '')}_{name}.csv"
        with atomic_path(path) as tmp, tmp.open("w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["scene_id", "im_id", "obj_id", "score", "R", "t", "time"])
            for r in rows:
                if r["mode"] == mode and f"t_{r['translation']}" == t_name and r["R"] is not None:
                    writer.writerow([r["scene_id"], r["im_id"], r["obj_id"], f"{r['score']:.6f}",
                                     " ".join(f"{x:.8f}" for x in r["R"].flatten()),
                                     " ".join(f"{x:.4f}" for x in r["t"]), f"{r['time']:.4f}"])
    atomic_write_json(out / "results.json", summary)
    lines = [f"# BOP evaluation: {name}", "",
             f"{summary['targets']} targets (visible >= {summary['options']['min_visib_fract']}; "
             f"{summary['skipped_below_visib']} below it skipped); model {summary['options']['ckpt']}; "
             "recalls in %, the mean over objects.", "",
             "| mode | translation | VSD recall (0.3, tau 20 mm) | AR MSSD | AR MSPD | rotation Acc30 | rotation median (deg) | translation error median (mm) |",
             "|---|---|---|---|---|---|---|---|"]
    for key, entry in summary["table"].items():
        mode, t_name = key.split("/")
        m, p = entry["mean"], entry["pooled"]
        lines.append(f"| {mode} | {'ground truth' if t_name == 't_gt' else 'from the box'} | {m['vsd_recall']:.1f} | "
                     f"{m['ar_mssd']:.1f} | {m['ar_mspd']:.1f} | {m['acc30']:.1f} | {p['rot_median_deg']:.1f} | "
                     f"{'-' if p['t_err_median_mm'] is None else format(p['t_err_median_mm'], '.1f')} |")
    atomic_write_text(out / "results.md", "\n".join(lines) + "\n")
