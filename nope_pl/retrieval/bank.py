"""Template banks: the latents of N candidate rotations, predicted once per reference.

NOPE never renders templates of a novel object: the U-Net ``F(e_ref, R_query_ref)`` predicts
what the reference would look like after each candidate rotation. A :class:`TemplateBank`
holds those predictions for B references, so that any number of queries of the same
reference can be matched against it without running the U-Net again.

Two template sets come from :mod:`nope_pl.geometry.viewpoints`:

- :func:`benchmark_templates`: the reference pose is KNOWN (the paper's protocol); templates
  are the icosphere cameras (level 2 upper hemisphere by default) relative to it.
- :func:`reference_frame_templates`: the reference pose is unknown (a user's photo); templates
  are defined around an assumed reference camera.

:meth:`TemplateBank.from_latents` builds the "CAD templates" upper bound instead: latents of
true renders of the object, encoded by the same encoder, with no U-Net involved.

``directions`` are the template camera directions (object centre -> camera, unit vectors) used
to find modes of the pose distribution on the viewpoint sphere and to plot it. Any rigid
rotation of them gives the same modes; :func:`directions_from_rotations` recovers them, in the
reference camera frame, from the candidate rotations alone.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import torch
from torch import Tensor

from nope_pl.geometry.conventions import camera_polar_deg
from nope_pl.geometry.viewpoints import (
    benchmark_template_rotations,
    reference_frame_template_rotations,
    viewpoint_directions,
)

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "TEMPLATE_SETTINGS",
    "TemplateSetting",
    "TemplateBank",
    "TemplateSet",
    "UNetCallable",
    "benchmark_templates",
    "build_template_bank",
    "directions_from_rotations",
    "reference_frame_templates",
    "resolve_template_setting",
    "templates_for",
]

#: ``unet(ref_latent (M, c, h, w), R_query_ref (M, 3, 3)) -> (M, c, h, w)`` predicted latent.
UNetCallable = Callable[[Tensor, Tensor], Tensor]

#: U-Net items (reference x template pairs) per forward pass when building a bank.
DEFAULT_CHUNK_SIZE = 64

_HALF_DTYPES = (torch.float16, torch.bfloat16)


def directions_from_rotations(R_query_ref: Tensor) -> Tensor:
    """Template camera directions, in the reference camera frame, from candidate rotations.

    A look-at camera's +z row points from the camera to the object centre, so the direction
    centre -> template camera is minus the third row of ``R_template``. Expressed in the
    reference camera frame (``R_query_ref = R_template @ R_ref.T``) that is minus the third row
    of ``R_query_ref``. Templates that differ only by an in-plane roll share a direction.

    Args:
        R_query_ref: (..., 3, 3) candidate rotations reference camera -> template camera.

    Returns:
        (..., 3) unit directions, equal to ``R_ref @ d_obj`` for object-frame directions d_obj.
    """
    return -R_query_ref[..., 2, :]


@dataclass
class TemplateSet:
    """Candidate rotations and the camera direction of each, before any latent is predicted."""

    R_templates: Tensor  # (N, 3, 3) or (B, N, 3, 3) candidate R_query_ref
    directions: Tensor  # (N, 3) unit, centre -> template camera, object (template) frame

    @property
    def num_templates(self) -> int:
        return self.R_templates.shape[-3]


def benchmark_templates(R_ref: Tensor, level: int = 2) -> TemplateSet:
    """The paper's benchmark templates: upper-hemisphere icosphere cameras around a KNOWN reference.

    Args:
        R_ref: (B, 3, 3) or (3, 3) object-to-reference-camera rotation.
        level: icosphere level (paper numbering; 2 gives 337 upper-hemisphere viewpoints).

    Returns:
        ``R_templates`` (B, N, 3, 3) or (N, 3, 3) = ``R_template @ R_ref.T``; ``directions`` (N, 3)
        in the object frame (the icosphere directions).
    """
    R_templates = benchmark_template_rotations(R_ref, level, "upper")
    directions = viewpoint_directions(level, "upper", dtype=R_ref.dtype).to(R_ref.device)
    return TemplateSet(R_templates, directions)


def reference_frame_templates(
    level: int = 2, ref_polar_deg: float | None = None, dtype: torch.dtype = torch.float32
) -> TemplateSet:
    """Templates around an ASSUMED reference camera (reference pose unknown).

    See :func:`nope_pl.geometry.viewpoints.reference_frame_template_rotations`: the full sphere
    without a hint, the upper hemisphere when the reference's polar angle ``ref_polar_deg`` is
    given. ``directions`` are in the frame of the assumed object (+z up).
    """
    R_templates = reference_frame_template_rotations(level, ref_polar_deg, dtype=dtype)
    hemisphere = "full" if ref_polar_deg is None else "upper"
    return TemplateSet(R_templates, viewpoint_directions(level, hemisphere, dtype=dtype))


#: the template settings, by what is known of the reference camera (docs/conventions.md)
TEMPLATE_SETTINGS = ("benchmark", "reference_frame", "reference_frame_hint")
TemplateSetting = Literal["benchmark", "reference_frame", "reference_frame_hint"]


def resolve_template_setting(
    setting: str, R_ref_known: bool, polar_known: bool
) -> TemplateSetting:
    """The setting to use: ``auto`` picks the most informed one that the inputs allow.

    ``auto``: ``benchmark`` when the reference pose is known, else ``reference_frame_hint``
    when its polar angle (elevation) is known, else ``reference_frame``. An explicit setting
    is checked against what it needs; errors name the parameters (``R_ref``, ``polar_deg``).
    """
    if setting == "auto":
        if R_ref_known:
            return "benchmark"
        return "reference_frame_hint" if polar_known else "reference_frame"
    if setting not in TEMPLATE_SETTINGS:
        raise ValueError(f"template setting {setting!r}: one of auto, {', '.join(TEMPLATE_SETTINGS)}")
    if setting == "benchmark" and not R_ref_known:
        raise ValueError("template setting 'benchmark' needs the reference pose (R_ref)")
    if setting == "reference_frame_hint" and not (polar_known or R_ref_known):
        raise ValueError("template setting 'reference_frame_hint' needs the reference's polar "
                         "angle (polar_deg) or its pose (R_ref)")
    return setting  # type: ignore[return-value]


def templates_for(
    setting: str,
    level: int,
    R_ref: Tensor | None = None,
    polar_deg: float | Sequence[float] | Tensor | None = None,
    batch_size: int | None = None,
    dtype: torch.dtype = torch.float32,
) -> TemplateSet:
    """The candidate rotations of a template setting: the one place that dispatches on it.

    Args:
        setting: ``benchmark`` | ``reference_frame`` | ``reference_frame_hint`` (see
            :func:`resolve_template_setting` for ``auto``).
        level: icosphere level (2: 337 upper-hemisphere / 642 full-sphere templates).
        R_ref: (3, 3) or (B, 3, 3) object -> reference camera, when known. ``benchmark`` needs
            it; ``reference_frame_hint`` reads the polar angle from it when ``polar_deg`` is
            None; it also sets the batch size and device.
        polar_deg: the reference camera's polar angle (90 - elevation), a float or one per
            pair (B,) for ``reference_frame_hint``.
        batch_size: B for ``reference_frame`` / ``reference_frame_hint`` without ``R_ref``.

    Returns:
        :class:`TemplateSet` with ``R_templates`` (N, 3, 3), or (B, N, 3, 3) when batched.
    """
    batched = (R_ref is not None and R_ref.dim() == 3) or batch_size is not None or (
        polar_deg is not None and not isinstance(polar_deg, (int, float)))
    if R_ref is not None:
        dtype = R_ref.dtype
    device = R_ref.device if R_ref is not None else torch.device("cpu")
    if setting == "benchmark":
        if R_ref is None:
            raise ValueError("template setting 'benchmark' needs the reference pose (R_ref)")
        return benchmark_templates(R_ref, level)
    if setting == "reference_frame":
        t = reference_frame_templates(level, None, dtype=dtype)
        if not batched:
            return TemplateSet(t.R_templates.to(device), t.directions.to(device))
        B = batch_size if batch_size is not None else (len(R_ref) if R_ref is not None else len(polar_deg))
        return TemplateSet(t.R_templates.to(device).expand(B, -1, -1, -1), t.directions.to(device))
    if setting == "reference_frame_hint":
        if polar_deg is None:
            if R_ref is None:
                raise ValueError("template setting 'reference_frame_hint' needs polar_deg or R_ref")
            polar_deg = camera_polar_deg(R_ref)
        if isinstance(polar_deg, Tensor):
            polar_deg = polar_deg.tolist()
        if isinstance(polar_deg, (int, float)):
            t = reference_frame_templates(level, float(polar_deg), dtype=dtype)
            if not batched:
                return TemplateSet(t.R_templates.to(device), t.directions.to(device))
            polar_deg = [float(polar_deg)] * (batch_size or len(R_ref))
        per_hint = {p: reference_frame_templates(level, p, dtype=dtype) for p in set(polar_deg)}
        R = torch.stack([per_hint[p].R_templates for p in polar_deg]).to(device)
        return TemplateSet(R, per_hint[polar_deg[0]].directions.to(device))
    raise ValueError(f"template setting {setting!r}: one of {', '.join(TEMPLATE_SETTINGS)}")


@dataclass
class TemplateBank:
    """Template latents of B references, each over the same number N of candidate rotations.

    Latents are stored in float32 whatever precision predicted them. ``R_templates`` are the
    rotations :func:`nope_pl.retrieval.matching.match` returns for the best templates:
    ``R_query_ref`` for banks built from a reference (:func:`build_template_bank`), or whatever
    the caller stored (e.g. absolute ``R_cam_obj`` of CAD template renders).
    A bank with B = 1 is matched against a batch of queries of that one reference.
    """

    R_templates: Tensor  # (B, N, 3, 3)
    latents: Tensor  # (B, N, c, h, w) float32
    directions: Tensor  # (N, 3) shared, or (B, N, 3); unit, centre -> template camera

    def __post_init__(self) -> None:
        if self.latents.dim() != 5:
            raise ValueError(f"latents must be (B, N, c, h, w), got {tuple(self.latents.shape)}")
        B, N = self.latents.shape[:2]
        if self.R_templates.shape != (B, N, 3, 3):
            raise ValueError(
                f"R_templates must be (B, N, 3, 3) = {(B, N, 3, 3)}, "
                f"got {tuple(self.R_templates.shape)}"
            )
        if self.directions.dim() == 3 and self.directions.shape[0] == 1:
            self.directions = self.directions[0]  # one grid for every reference
        if self.directions.shape not in ((N, 3), (B, N, 3)):
            raise ValueError(
                f"directions must be (N, 3) or (B, N, 3) with B={B}, N={N}, "
                f"got {tuple(self.directions.shape)}"
            )

    @property
    def batch_size(self) -> int:
        return self.latents.shape[0]

    @property
    def num_templates(self) -> int:
        return self.latents.shape[1]

    @property
    def latent_shape(self) -> tuple[int, ...]:
        return tuple(self.latents.shape[2:])

    @cached_property
    def sq_norms(self) -> Tensor:
        """(B, N) float32 squared L2 norm of each template latent (summed over c, h, w)."""
        flat = self.latents.flatten(2).float()
        return (flat * flat).sum(-1)

    def select(self, index: int | slice | Tensor) -> TemplateBank:
        """The bank of a subset of references (an int keeps a batch dimension of 1)."""
        if isinstance(index, int):
            index = slice(index, index + 1)
        directions = self.directions if self.directions.dim() == 2 else self.directions[index]
        return TemplateBank(self.R_templates[index], self.latents[index], directions)

    def to(self, device: torch.device | str) -> TemplateBank:
        return TemplateBank(
            self.R_templates.to(device), self.latents.to(device), self.directions.to(device)
        )

    @classmethod
    def from_latents(
        cls, latents: Tensor, R_templates: Tensor, directions: Tensor | None = None
    ) -> TemplateBank:
        """A bank whose latents are given, e.g. encoded true renders ("CAD templates").

        Args:
            latents: (N, c, h, w) or (B, N, c, h, w) template latents.
            R_templates: (N, 3, 3) or (B, N, 3, 3) rotation associated with each template.
            directions: (N, 3) or (B, N, 3); default :func:`directions_from_rotations`.
        """
        if latents.dim() == 4:
            latents = latents.unsqueeze(0)
        B, N = latents.shape[:2]
        if directions is None:
            directions = directions_from_rotations(R_templates)
        R_templates = _expand_rotations(R_templates, B, N)
        return cls(R_templates.to(latents.device), latents.float(), directions.to(latents.device))


def _expand_rotations(R_templates: Tensor, B: int, N: int | None = None) -> Tensor:
    if R_templates.dim() == 3:
        R_templates = R_templates.unsqueeze(0).expand(B, -1, -1, -1)
    if R_templates.dim() != 4 or R_templates.shape[0] != B or R_templates.shape[-2:] != (3, 3):
        raise ValueError(
            f"R_templates must be (N, 3, 3) or (B={B}, N, 3, 3), got {tuple(R_templates.shape)}"
        )
    if N is not None and R_templates.shape[1] != N:
        raise ValueError(f"expected N={N} template rotations, got {R_templates.shape[1]}")
    return R_templates


def _precision_context(device: torch.device, dtype: torch.dtype | None):
    if dtype is None or dtype == torch.float32:
        return contextlib.nullcontext()
    if dtype not in _HALF_DTYPES:
        raise ValueError(f"dtype must be None, float32, float16 or bfloat16, got {dtype}")
    return torch.autocast(device_type=device.type, dtype=dtype)


def build_template_bank(
    unet: UNetCallable,
    ref_latent: Tensor,
    R_templates: Tensor,
    directions: Tensor | None = None,
    chunk_size: int | None = DEFAULT_CHUNK_SIZE,
    dtype: torch.dtype | None = None,
    device: torch.device | str | None = None,
) -> TemplateBank:
    """Predict the latents of every template of every reference with the U-Net, in chunks.

    The B * N (reference, template) pairs are flattened and sent through ``unet`` in forward
    passes of at most ``chunk_size`` items under :func:`torch.inference_mode`; the reference
    latents are gathered per chunk, never materialised N times.

    Args:
        unet: ``unet(ref_latent (M, c, h, w), R_query_ref (M, 3, 3)) -> (M, c, h, w)``, already
            on ``device`` and in eval mode.
        ref_latent: (B, c, h, w) encoded reference images.
        R_templates: (N, 3, 3) shared or (B, N, 3, 3) per-reference candidate ``R_query_ref``.
        directions: (N, 3) or (B, N, 3) template camera directions; default
            :func:`directions_from_rotations` (reference camera frame).
        chunk_size: items per forward pass; None runs all B * N at once.
        dtype: None / float32 for full precision, or float16 / bfloat16 to run the U-Net under
            :func:`torch.autocast` (bfloat16 is the realistic half type on CPU). The stored
            latents are float32 either way.
        device: where to run; default the device of ``ref_latent``.

    Returns:
        :class:`TemplateBank` with ``latents`` (B, N, c, h, w) float32 on ``device``.
    """
    if ref_latent.dim() != 4:
        raise ValueError(f"ref_latent must be (B, c, h, w), got {tuple(ref_latent.shape)}")
    if chunk_size is not None and chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1 or None, got {chunk_size}")
    device = torch.device(device) if device is not None else ref_latent.device
    ref_latent = ref_latent.to(device=device, dtype=torch.float32)
    B, latent_shape = ref_latent.shape[0], tuple(ref_latent.shape[1:])
    R_templates = _expand_rotations(R_templates.to(device=device, dtype=torch.float32), B)
    N = R_templates.shape[1]
    if directions is None:
        directions = directions_from_rotations(R_templates)
    if isinstance(unet, torch.nn.Module) and unet.training:
        warnings.warn("build_template_bank: the U-Net is in training mode", stacklevel=2)

    total = B * N
    step = total if chunk_size is None else chunk_size
    R_flat = R_templates.reshape(total, 3, 3)
    # Allocated outside inference mode so the bank holds ordinary tensors (usable with autograd).
    latents = torch.empty((total, *latent_shape), dtype=torch.float32, device=device)
    with torch.inference_mode(), _precision_context(device, dtype):
        for start in range(0, total, step):
            items = torch.arange(start, min(start + step, total), device=device)
            predicted = unet(ref_latent[items // N], R_flat[items])  # (M, c, h, w)
            if tuple(predicted.shape) != (len(items), *latent_shape):
                raise ValueError(
                    f"unet returned {tuple(predicted.shape)}, expected {(len(items), *latent_shape)}"
                )
            latents[start : start + len(items)] = predicted.float()
    return TemplateBank(R_templates, latents.view(B, N, *latent_shape), directions.to(device))
