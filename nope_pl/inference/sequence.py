"""One reference, many queries: a folder of images or a video against one template bank.

The U-Net runs once, for the reference (:meth:`NopePoseEstimator.reference_bank`); every
frame then costs one encoder pass and one nearest-neighbour search. ``python -m nope_pl pose
--ref R --query-dir DIR`` (or ``--query-video FILE``) writes one record per frame
(``frames.csv``, ``frames.jsonl``) and ``rotation.png``, the estimated rotation over time.

Frames are located like single queries: their alpha channel (RGBA files), one box for every
frame (``--query-bbox``), or the whole frame (``--no-crop``, or a frame on black).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from nope_pl.atomic import atomic_write_json, atomic_write_text
from nope_pl.inference.images import BBox, InputError, prepare_image, read_image

__all__ = ["IMAGE_SUFFIXES", "Frame", "SequenceResult", "iter_frames", "track", "write_sequence"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


@dataclass
class Frame:
    index: int  # position in the folder's sorted order, or the video frame number
    image: np.ndarray  # (H, W, 3) RGB or (H, W, 4) RGBA uint8
    source: str  # file name, or "<video>#<frame>"
    time_s: float | None = None  # video timestamp


def iter_frames(
    query_dir: str | Path | None = None,
    video: str | Path | None = None,
    every: int = 1,
    max_frames: int | None = None,
) -> Iterator[Frame]:
    """The frames of a folder (image files in name order) or of a video file (OpenCV)."""
    if (query_dir is None) == (video is None):
        raise InputError("give one of --query-dir DIR or --query-video FILE")
    if every < 1:
        raise InputError(f"--every {every}: must be at least 1")
    count = 0
    if query_dir is not None:
        folder = Path(query_dir)
        if not folder.is_dir():
            raise InputError(f"--query-dir {folder}: no such directory")
        files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise InputError(f"--query-dir {folder}: no image files ({', '.join(IMAGE_SUFFIXES)})")
        for i, path in enumerate(files[::every]):
            if max_frames is not None and count >= max_frames:
                return
            yield Frame(i * every, read_image(path, "--query-dir"), str(path))
            count += 1
        return
    import cv2

    path = Path(video)
    if not path.is_file():
        raise InputError(f"--query-video {path}: file not found")
    capture = cv2.VideoCapture(str(path))
    if not capture.isOpened():
        raise InputError(f"--query-video {path}: OpenCV cannot open it as a video")
    fps = capture.get(cv2.CAP_PROP_FPS) or 0.0
    index = 0
    try:
        while max_frames is None or count < max_frames:
            ok, bgr = capture.read()
            if not ok:
                break
            if index % every == 0:
                rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
                yield Frame(index, rgb, f"{path}#{index}", index / fps if fps > 0 else None)
                count += 1
            index += 1
    finally:
        capture.release()
    if count == 0:
        raise InputError(f"--query-video {path}: no frame could be read")


@dataclass
class SequenceResult:
    records: list[dict] = field(default_factory=list)
    bank_s: float = 0.0  # predicting the reference's templates (once)
    frames_s: float = 0.0  # every frame: preparation, encoding, matching

    @property
    def fps(self) -> float:
        return len(self.records) / self.frames_s if self.frames_s > 0 else float("nan")


def _angle_deg(R: torch.Tensor) -> float:
    cos = ((torch.diagonal(R).sum() - 1) / 2).clamp(-1, 1)
    return float(torch.rad2deg(torch.acos(cos)))


def track(
    estimator,
    ref_bank,
    frames: Iterator[Frame],
    bbox: BBox | str | None = None,
    progress: bool = True,
) -> SequenceResult:
    """Match every frame against one reference's bank (``estimator`` a NopePoseEstimator)."""
    from nope_pl.progress import Progress

    out = SequenceResult()
    counter = Progress(None, "frames", "frame", disable=not progress)
    start = time.perf_counter()
    for frame in frames:
        prepared = prepare_image(frame.image, estimator.image_size, bbox=bbox,
                                 margin=estimator.margin, name=frame.source,
                                 bbox_name="--query-bbox")
        result = estimator.match(ref_bank, prepared)
        R = result.R_query_ref
        out.records.append({
            "frame": frame.index,
            "time_s": frame.time_s,
            "source": frame.source,
            "R_query_ref": [[round(float(x), 6) for x in row] for row in R],
            "angle_deg": round(_angle_deg(R), 3),  # rotation away from the reference view
            "score": round(float(result.prob[result.pred_idx]), 6),
            "confidence": None if result.confidence is None else round(result.confidence, 6),
            "num_modes": len(result.mode_indices),
            "is_ambiguous": result.is_ambiguous,
            "normalized_entropy": round(result.normalized_entropy, 4),
            "template_setting": result.template_setting,
            # reference_frame_marginal: the elevation hypothesis this frame's answer stands on
            **({"ref_elevation_deg": result.ref_elevation["top1_elevation_deg"]}
               if "top1_elevation_deg" in (result.ref_elevation or {}) else {}),
            # the frame's own estimated elevation, where it weighed the templates (query_elevation)
            **({"query_elevation_deg": result.query_elevation["elevation_deg"]}
               if result.query_elevation else {}),
            "warnings": list(prepared.warnings),
        })
        counter.update(1)
    out.frames_s = time.perf_counter() - start
    counter.close()
    return out


def write_sequence(result: SequenceResult, out_dir: str | Path, ref_elevation: dict | None) -> Path:
    """``frames.jsonl`` (one record per frame), ``frames.csv``, ``rotation.png``, ``sequence.json``."""
    from nope_pl.viz.sequence_plot import plot_rotation_over_time

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "frames.jsonl", "".join(json.dumps(r) + "\n" for r in result.records))
    lines = ["frame,time_s,source,angle_deg,score,confidence,num_modes,is_ambiguous,R_query_ref_row_major"]
    for r in result.records:
        R = " ".join(f"{x:.6f}" for row in r["R_query_ref"] for x in row)
        t = "" if r["time_s"] is None else f"{r['time_s']:.3f}"
        c = "" if r["confidence"] is None else f"{r['confidence']:.6f}"
        lines.append(f"{r['frame']},{t},{r['source']},{r['angle_deg']:.3f},{r['score']:.6f},{c},"
                     f"{r['num_modes']},{int(r['is_ambiguous'])},{R}")
    atomic_write_text(out / "frames.csv", "\n".join(lines) + "\n")
    summary = {"frames": len(result.records), "bank_s": round(result.bank_s, 3),
               "frames_s": round(result.frames_s, 3), "fps": round(result.fps, 2),
               "ref_elevation": ref_elevation}
    atomic_write_json(out / "sequence.json", summary)
    plot_rotation_over_time(result.records, out / "rotation.png")
    return out
