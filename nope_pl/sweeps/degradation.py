"""Real-photo degradations of the query image, one at a time (docs/pose.md, "Robustness").

Renders are clean: sharp, well exposed, object centred, camera upright, background removed
exactly. Photos are not. Each degradation below turns the renders of held-out objects into one
thing a photo does, at a fixed strength, so a table says which ones a model tolerates:

===================  ==========================================================================
``clean``            the render itself (the reference row)
``jpeg_q20``         JPEG at quality 20 (OpenCV's codec), as a phone's messaging app sends it
``overexposed``      exposure gain 1.8, clipped
``underexposed``     exposure gain 0.4
``blur``             Gaussian defocus, sigma 1.2 px at 64 px
``noise``            sensor noise, sigma 0.06 (seeded per image)
``low_resolution``   the object seen at 1/3 of the resolution (a small object in a large photo,
                     cropped and resized by ``pose``)
``loose_box``        the object at 70 % of the frame (a box 1.4x too large)
``off_centre``       the object shifted by 12 % / 8 % of the frame (a box off its centre)
``roll_8deg``        the camera rolled by 8 degrees about its optical axis; the ground truth
                     rolls with it (``R_query <- R_z(-8 deg) R_query``, OpenCV camera frame)
``mask_fringe``      a mask 3 px too large over a cluttered background: a fringe of clutter
===================  ==========================================================================

By default the references stay clean and the queries are degraded; ``side="reference"``
degrades the references instead (a user's reference photo; the queries then stay clean, and
the templates are predicted again from each degraded reference). Every model sees the same
degraded images: the random ones are seeded by ``(seed, object, view)`` only, so a reference
shared by several pairs is degraded the same way in each. With ``exposure_match`` every degraded query is
then brought to its reference's brightness (:func:`nope_pl.data.exposure.match_exposure`, on
the query's non-black pixels), as ``pose --exposure-match`` does.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import cv2
import kornia
import numpy as np
import torch

from nope_pl.data.augment import clutter
from nope_pl.data.batch import PairBatch
from nope_pl.data.datamodule import PairDataModule
from nope_pl.data.exposure import match_exposure
from nope_pl.data.occlusion import occlusion_sample_ids
from nope_pl.geometry import relative_rotation
from nope_pl.lit.base import PoseModule
from nope_pl.metrics import PoseErrorResult
from nope_pl.sweeps.perturb import SweepProgress, evaluate_query_variants

__all__ = ["DEGRADATIONS", "ROLL_DEG", "SIDES", "camera_roll", "evaluate_under_degradations"]

ROLL_DEG = 8.0


def _with_query(batch: PairBatch, image: torch.Tensor, **fields) -> PairBatch:
    return dataclasses.replace(batch, query_image=image.clamp(0, 1), query_latent=None, **fields)


def _generator(seed: int, ids: torch.Tensor, salt: int) -> list[torch.Generator]:
    return [torch.Generator().manual_seed((seed * 1_000_003 + int(i) * 7919 + salt) % (2**63))
            for i in ids.tolist()]


def _jpeg(batch, ids, seed, quality: int = 20):
    out = []
    for img in batch.query_image.cpu():
        rgb = (img.permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
        ok, buf = cv2.imencode(".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
        dec = cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]
        out.append(torch.from_numpy(np.ascontiguousarray(dec)).permute(2, 0, 1).float() / 255)
    return _with_query(batch, torch.stack(out).to(batch.query_image.device))


def _gain(gain: float):
    return lambda batch, ids, seed: _with_query(batch, batch.query_image * gain)


def _blur(batch, ids, seed):
    return _with_query(batch, kornia.filters.gaussian_blur2d(batch.query_image, (7, 7), (1.2, 1.2)))


def _noise(batch, ids, seed):
    gens = _generator(seed, ids, 11)
    shape = batch.query_image.shape[1:]
    noise = torch.stack([torch.randn(shape, generator=g) for g in gens]).to(batch.query_image)
    return _with_query(batch, batch.query_image + 0.06 * noise)


def _low_resolution(batch, ids, seed):
    img = batch.query_image
    small = kornia.geometry.transform.rescale(img, 1 / 3, antialias=True)
    return _with_query(batch, kornia.geometry.transform.resize(small, img.shape[-2:]))


def _affine(batch, scale: float = 1.0, shift: tuple[float, float] = (0.0, 0.0)):
    img = batch.query_image
    h, w = img.shape[-2:]
    centre = torch.tensor([[w / 2 - 0.5, h / 2 - 0.5]], device=img.device).expand(len(img), 2)
    M = kornia.geometry.transform.get_rotation_matrix2d(
        centre, torch.zeros(len(img), device=img.device),
        torch.full((len(img), 2), scale, device=img.device))
    M[:, 0, 2] += shift[0] * w
    M[:, 1, 2] += shift[1] * h
    return kornia.geometry.transform.warp_affine(img, M, (h, w), padding_mode="zeros")


def camera_roll(angle_deg: float, dtype=torch.float32) -> torch.Tensor:
    """(3, 3) rotation of the camera frame for an image rotated by ``angle_deg``
    counter-clockwise on screen (``kornia.geometry.transform.rotate`` with a positive angle):
    ``R_query <- camera_roll(a) @ R_query``. In the OpenCV frame (y down) that is ``R_z(-a)``."""
    a = math.radians(-angle_deg)
    c, s = math.cos(a), math.sin(a)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=dtype)


def _roll(batch, ids, seed):
    img = batch.query_image
    angle = torch.full((len(img),), ROLL_DEG, device=img.device)
    rolled = kornia.geometry.transform.rotate(img, angle)
    Rz = camera_roll(ROLL_DEG, batch.R_query.dtype).to(batch.R_query.device)
    return _with_query(batch, rolled, R_query=Rz @ batch.R_query, R_query_ref=Rz @ batch.R_query_ref)


def _mask_fringe(batch, ids, seed, px: int = 3):
    img, mask = batch.query_image, batch.query_mask
    if mask is None:
        raise ValueError("mask_fringe needs the query masks (serve_images=True)")
    loose = kornia.morphology.dilation(mask, torch.ones(2 * px + 1, 2 * px + 1, device=mask.device))
    scene = clutter(img.shape[1:], _generator(seed, ids, 23), img.device)
    fringe = (loose - mask).clamp(0, 1)
    return _with_query(batch, img * mask + scene * fringe)


#: which image of a pair a degradation sweep changes
SIDES = ("query", "reference")


def _swap(batch: PairBatch) -> PairBatch:
    """The pair seen the other way round (reference <-> query), so a query degradation can
    degrade the reference; swapping twice restores the batch, with ``R_query_ref`` recomputed
    from the (possibly rolled) camera rotations."""
    return dataclasses.replace(
        batch,
        ref_image=batch.query_image, query_image=batch.ref_image,
        ref_mask=batch.query_mask, query_mask=batch.ref_mask,
        R_ref=batch.R_query, R_query=batch.R_ref,
        R_query_ref=relative_rotation(batch.R_ref, batch.R_query),
        view_idx=batch.view_idx.flip(1),
        ref_latent=batch.query_latent, query_latent=batch.ref_latent,
    )


#: name -> (what it imitates, variant(batch, ids, seed) -> degraded batch)
DEGRADATIONS: dict[str, tuple[str, Callable]] = {
    "clean": ("the render itself", lambda batch, ids, seed: _with_query(batch, batch.query_image)),
    "jpeg_q20": ("JPEG quality 20", _jpeg),
    "overexposed": ("exposure gain 1.8, clipped", _gain(1.8)),
    "underexposed": ("exposure gain 0.4", _gain(0.4)),
    "blur": ("Gaussian defocus, sigma 1.2 px", _blur),
    "noise": ("sensor noise, sigma 0.06", _noise),
    "low_resolution": ("object at 1/3 resolution", _low_resolution),
    "loose_box": ("object at 70 % of the frame",
                  lambda batch, ids, seed: _with_query(batch, _affine(batch, scale=0.7))),
    "off_centre": ("object shifted 12 % / 8 %",
                   lambda batch, ids, seed: _with_query(batch, _affine(batch, shift=(0.12, 0.08)))),
    "roll_8deg": (f"camera rolled {ROLL_DEG:g} deg (ground truth rolled too)", _roll),
    "mask_fringe": ("mask 3 px too large over clutter", _mask_fringe),
}


def evaluate_under_degradations(
    model: PoseModule,
    datamodule: PairDataModule,
    split: str,
    names: list[str] | None = None,
    seed: int = 0,
    device: str | torch.device = "cpu",
    exposure_match: bool = False,
    side: str = "query",
    exposure_tolerance: float = 1.0,
    progress: SweepProgress | None = None,
) -> dict[str, PoseErrorResult]:
    """Top-1 errors of ``model`` on ``split`` for each named degradation (default: all).

    ``side``: ``query`` (default) or ``reference``, the image of each pair that is degraded.
    ``exposure_match``: each query is then matched to its reference's exposure (gains within
    ``[1 / exposure_tolerance, exposure_tolerance]`` left at 1).
    ``progress``: resume an interrupted sweep (:class:`~nope_pl.sweeps.perturb.SweepProgress`).
    """
    names = list(DEGRADATIONS) if names is None else list(names)
    unknown = [n for n in names if n not in DEGRADATIONS]
    if unknown:
        raise ValueError(f"unknown degradation(s) {unknown}; known: {', '.join(DEGRADATIONS)}")
    if side not in SIDES:
        raise ValueError(f"side {side!r}: one of {', '.join(SIDES)}")

    def degrade(fn, batch, ids):
        if side == "query":
            return fn(batch, ids, seed)
        swapped = _swap(batch)
        ref_ids = occlusion_sample_ids(swapped.object_idx, swapped.view_idx[:, 1])
        return _swap(fn(swapped, ref_ids, seed))

    def bind(fn):
        def variant(batch, ids):
            degraded = degrade(fn, batch, ids)
            if exposure_match:
                image, _ = match_exposure(degraded.query_image, degraded.ref_image, None,
                                          None if side == "reference" else degraded.ref_mask,
                                          tolerance=exposure_tolerance)
                degraded = dataclasses.replace(degraded, query_image=image, query_latent=None)
            return degraded

        return variant

    variants = {n: bind(DEGRADATIONS[n][1]) for n in names}
    return evaluate_query_variants(model, datamodule, split, variants, device,
                                   desc="degradation sweep", progress=progress,
                                   settings={"seed": seed, "side": side, "exposure_match": exposure_match,
                                             "exposure_tolerance": exposure_tolerance})
