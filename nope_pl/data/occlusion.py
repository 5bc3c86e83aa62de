"""Occlusion augmentation of the paper's robustness study: a Gaussian-noise rectangle on the object.

For each image, the object's 2D bounding box is read from its mask; a rectangle covering
``ratio`` of that box's AREA is placed at a random position INSIDE the box, with a random aspect
ratio, and its pixels are replaced by Gaussian noise clipped to [0, 1]. ``ratio`` 0.05 ... 0.25
are the paper's occlusion levels (5 % ... 25 % of the bbox covered).

Sampling, per image:

1. bbox ``[x0, x1] x [y0, y1]`` (inclusive pixels) of ``mask > 0.5``; size ``bw x bh``.
2. target area ``A = ratio * bw * bh``; aspect (height / width) ``a`` log-uniform in
   ``aspect_range``; ``h = sqrt(A a)``, ``w = sqrt(A / a)``. If the rectangle does not fit at that
   aspect, the aspect is clamped so it does: ``h = min(h, bh)`` and then ``w = A / h`` (or the
   same with the roles swapped). Both sides are then rounded to whole pixels, choosing the
   rounding of ``h`` whose ``h * round(A / h)`` is closest to ``A``, so the covered area matches
   ``A`` up to pixel rounding.
3. top-left corner uniform over the positions that keep the rectangle inside the bbox.
4. noise ``N(noise_mean, noise_std^2)`` per pixel and channel, clipped to [0, 1].

The rectangle maths uses kornia's box helpers (:func:`kornia.geometry.bbox.bbox_generator`,
:func:`kornia.geometry.bbox.bbox_to_mask`), as kornia's ``RandomErasing`` does; kornia's own
erasing generator cannot be used as is because it samples over the whole image, not inside a
per-image box given by a mask, and draws from the global RNG.

Reproducibility: with an integer ``seed``, every image draws from its own ``torch.Generator``
seeded from ``(seed, sample_id)``, so an image gets the same occluder whatever batch it is in,
on any device, and every model of a sweep sees identical occluded queries. ``sample_id`` should
identify the image, e.g. :func:`occlusion_sample_ids` of the batch's object and query-view
indices; without ids, the position in the batch is used (reproducible only for identical
batches). With ``seed=None`` the global RNG is used (a plain training augmentation).

Empty masks: ``on_empty="raise"`` (default) raises ``ValueError`` naming the offending samples;
``on_empty="skip"`` leaves those images untouched, which the returned occluder mask flags (all
zeros for them).
"""

from __future__ import annotations

import math
from typing import Literal

import torch
from kornia.geometry.bbox import bbox_generator, bbox_to_mask
from torch import nn

__all__ = ["GaussianNoiseOcclusion", "mask_bbox", "occlusion_sample_ids"]

# Mixing constants (SplitMix64) turning (seed, sample_id) into well-spread generator seeds.
_MASK64 = (1 << 64) - 1
_GOLDEN_GAMMA = 0x9E3779B97F4A7C15

#: Views per object in a split (5 reference and 5 query renders, docs/dataset_format.md); used
#: only to build unique ids, any upper bound on the number of views works.
_VIEW_ID_STRIDE = 1000


def _mix_seed(seed: int, sample_id: int) -> int:
    z = (seed * _GOLDEN_GAMMA + (sample_id + 1) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
    return (z ^ (z >> 31)) & ((1 << 63) - 1)


def occlusion_sample_ids(object_idx: torch.Tensor, query_view_idx: torch.Tensor) -> torch.Tensor:
    """(B,) long id of each query image: ``object_idx * 1000 + query_view_idx``.

    With a :class:`~nope_pl.data.batch.PairBatch`:
    ``occlusion_sample_ids(batch.object_idx, batch.view_idx[:, 1])``. A query image shared by
    several pairs thus gets the same occluder in each of them.
    """
    if (query_view_idx >= _VIEW_ID_STRIDE).any():
        raise ValueError(f"view indices must be < {_VIEW_ID_STRIDE}")
    return object_idx.long() * _VIEW_ID_STRIDE + query_view_idx.long()


def mask_bbox(mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Inclusive pixel bounding box of ``mask > 0.5``.

    Args:
        mask: (B, 1, H, W).

    Returns:
        ``(box, valid)``: box (B, 4) long ``(x0, y0, x1, y1)`` inclusive (zeros where empty) and
        valid (B,) bool, False for empty masks.
    """
    fg = mask[:, 0] > 0.5  # (B, H, W)
    rows, cols = fg.any(dim=2), fg.any(dim=1)  # (B, H), (B, W)
    valid = rows.any(dim=1)
    H, W = fg.shape[-2:]
    ar_h = torch.arange(H, device=mask.device)
    ar_w = torch.arange(W, device=mask.device)
    y0 = torch.where(rows, ar_h, H).amin(dim=1)
    y1 = torch.where(rows, ar_h, -1).amax(dim=1)
    x0 = torch.where(cols, ar_w, W).amin(dim=1)
    x1 = torch.where(cols, ar_w, -1).amax(dim=1)
    box = torch.stack([x0, y0, x1, y1], dim=1) * valid.unsqueeze(1)
    return box, valid


def _rectangle_size(area: float, aspect: float, bw: int, bh: int) -> tuple[int, int]:
    """Whole-pixel (width, height) of area ~``area``, height/width ~``aspect``, fitting bw x bh."""
    h = math.sqrt(area * aspect)
    w = math.sqrt(area / aspect)
    if h > bh:  # too tall at this aspect: clamp the aspect so it fits
        h, w = bh, area / bh
    elif w > bw:
        w, h = bw, area / bw
    best: tuple[float, int, int] | None = None
    for h_int in {max(1, min(bh, math.floor(h))), max(1, min(bh, math.ceil(h)))}:
        w_int = max(1, min(bw, round(area / h_int)))
        err = abs(h_int * w_int - area)
        if best is None or err < best[0]:
            best = (err, w_int, h_int)
    assert best is not None
    return best[1], best[2]


class GaussianNoiseOcclusion(nn.Module):
    """Cover ``ratio`` of each object's bbox area with a Gaussian-noise rectangle.

    Args:
        ratio: fraction of the bbox AREA to cover, in [0, 1]; 0 is the identity.
        seed: base seed for per-image generators (see the module docstring); ``None`` draws
            from the global RNG.
        aspect_range: (min, max) of the rectangle's height / width, sampled log-uniformly;
            clamped per image where the rectangle would not fit the bbox.
        noise_mean: mean of the noise fill (images are in [0, 1]).
        noise_std: standard deviation of the noise fill; the fill is clipped to [0, 1].
        on_empty: ``"raise"`` or ``"skip"`` for images whose mask is empty.
    """

    def __init__(
        self,
        ratio: float,
        seed: int | None = 0,
        aspect_range: tuple[float, float] = (0.5, 2.0),
        noise_mean: float = 0.5,
        noise_std: float = 0.25,
        on_empty: Literal["raise", "skip"] = "raise",
    ) -> None:
        super().__init__()
        if not 0.0 <= ratio <= 1.0:
            raise ValueError(f"occlusion ratio must be in [0, 1], got {ratio}")
        lo, hi = aspect_range
        if not 0 < lo <= hi:
            raise ValueError(f"aspect_range must satisfy 0 < min <= max, got {aspect_range}")
        if noise_std < 0:
            raise ValueError(f"noise_std must be >= 0, got {noise_std}")
        if on_empty not in ("raise", "skip"):
            raise ValueError(f"on_empty must be 'raise' or 'skip', got {on_empty!r}")
        self.ratio = float(ratio)
        self.seed = seed
        self.aspect_range = (float(lo), float(hi))
        self.noise_mean = float(noise_mean)
        self.noise_std = float(noise_std)
        self.on_empty = on_empty

    def extra_repr(self) -> str:
        return (
            f"ratio={self.ratio}, seed={self.seed}, aspect_range={self.aspect_range}, "
            f"noise_mean={self.noise_mean}, noise_std={self.noise_std}, on_empty={self.on_empty!r}"
        )

    def _generator(self, sample_id: int) -> torch.Generator | None:
        if self.seed is None:
            return None
        return torch.Generator().manual_seed(_mix_seed(self.seed, sample_id))

    def sample_occluders(
        self, mask: torch.Tensor, sample_ids: torch.Tensor | None = None, channels: int = 3
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Draw the rectangles.

        Args:
            mask: (B, 1, H, W) object masks.
            sample_ids: (B,) integer id per image (see :func:`occlusion_sample_ids`).
            channels: channels C of the noise fill.

        Returns:
            ``(occluder, fill)``: occluder (B, 1, H, W) bool, True inside the rectangle (all False
            where ``ratio`` is 0 or a mask is skipped), and fill (B, C, H, W) noise in [0, 1].
        """
        if mask.dim() != 4 or mask.shape[1] != 1:
            raise ValueError(f"mask must be (B, 1, H, W), got {tuple(mask.shape)}")
        B, _, H, W = mask.shape
        if sample_ids is None:
            sample_ids = torch.arange(B)
        elif sample_ids.shape != (B,):
            raise ValueError(f"sample_ids must be ({B},), got {tuple(sample_ids.shape)}")
        box, valid = mask_bbox(mask)
        if not bool(valid.all()) and self.on_empty == "raise":
            empty = torch.nonzero(~valid).flatten().tolist()
            raise ValueError(f"empty object mask for batch samples {empty}; cannot occlude")
        log_lo, log_hi = math.log(self.aspect_range[0]), math.log(self.aspect_range[1])
        rects = torch.zeros(B, 4)  # (x, y, width, height); a zero size draws nothing
        noise = torch.empty(B, channels, H, W)
        for b, (x0, y0, x1, y1) in enumerate(box.tolist()):
            g = self._generator(int(sample_ids[b]))
            u_aspect, u_x, u_y = torch.rand(3, generator=g, dtype=torch.float64).tolist()
            noise[b] = torch.randn(channels, H, W, generator=g)
            if not valid[b] or self.ratio == 0.0:
                continue
            bw, bh = x1 - x0 + 1, y1 - y0 + 1
            aspect = math.exp(log_lo + u_aspect * (log_hi - log_lo))
            w, h = _rectangle_size(self.ratio * bw * bh, aspect, bw, bh)
            x = x0 + min(int(u_x * (bw - w + 1)), bw - w)
            y = y0 + min(int(u_y * (bh - h + 1)), bh - h)
            rects[b] = torch.tensor([x, y, w, h], dtype=torch.float32)
        rects = rects.to(mask.device)
        # Inclusive corners; a zero size puts the far corner before the start: an empty mask.
        boxes = bbox_generator(rects[:, 0], rects[:, 1], rects[:, 2], rects[:, 3])  # (B, 4, 2)
        occluder = bbox_to_mask(boxes, size=(H, W)).unsqueeze(1) > 0.5  # (B, 1, H, W)
        fill = (self.noise_mean + self.noise_std * noise.to(mask.device)).clamp(0.0, 1.0)
        return occluder, fill

    def forward(
        self,
        image: torch.Tensor,
        mask: torch.Tensor,
        sample_ids: torch.Tensor | None = None,
        return_occluder: bool = False,
    ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        """Occlude ``image``.

        Args:
            image: (B, C, H, W) in [0, 1] (RGB: C = 3).
            mask: (B, 1, H, W) object mask of ``image``.
            sample_ids: (B,) integer id per image (see :func:`occlusion_sample_ids`).
            return_occluder: also return the (B, 1, H, W) bool occluder mask.

        Returns:
            (B, C, H, W) occluded image (a new tensor), and the occluder mask if asked.
        """
        if (
            image.dim() != 4
            or image.shape[0] != mask.shape[0]
            or image.shape[-2:] != mask.shape[-2:]
        ):
            raise ValueError(
                f"image (B, C, H, W) and mask (B, 1, H, W) must match, got "
                f"{tuple(image.shape)} and {tuple(mask.shape)}"
            )
        if self.ratio == 0.0:
            out = image.clone()
            occluder = torch.zeros_like(mask, dtype=torch.bool)
        else:
            occluder, fill = self.sample_occluders(mask, sample_ids, channels=image.shape[1])
            out = torch.where(occluder, fill.to(image.dtype), image)
        return (out, occluder) if return_occluder else out
