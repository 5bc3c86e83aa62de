"""A user's image -> the model's input: object mask, square crop with a margin, black background.

Three ways to say where the object is, in order of precedence for the mask:

1. an explicit mask (a separate file or array, non-zero = object),
2. the image's alpha channel (RGBA),
3. a bounding box (the box itself becomes the mask),
4. none of these: non-black pixels (a render on a black background, the rule of
   :func:`nope_pl.data.dataset.load_rgba`).

The square crop is centred on the bounding box (given, or that of the mask); its side is the box's
longer side times ``1 + 2 * margin``. Where the square leaves the image it is padded with black.
``margin=None`` skips the object crop (the whole image, padded to a square): for images that
are already framed like the dataset's renders, e.g. the views of a dataset record.
The pixels are composited over black with the mask (as the training images are, see
:func:`nope_pl.data.dataset.rgba_to_tensors`) and resized to the model's square input size.

Default margin: dataset renders place the object so that its bounding sphere spans 90% of the
image; over 230 views of a ``render_dataset`` run (one object of each of the 23 categories, 10
views each) the object's longer bounding-box side spans a median of 78% of the image (10th-90th
percentile 55-91%). ``DEFAULT_MARGIN = 0.14`` gives a fill of ``1 / 1.28 = 78%``, so a user's
crop is framed like a typical training image.

Boxes are ``(x_min, y_min, x_max, y_max)`` in pixels, max exclusive (a box of the whole W x H
image is ``(0, 0, W, H)``).

Mask files: grey or RGB masks are read by their channels; an RGBA mask by its alpha when the
alpha varies, else by its colour channels (a uniform alpha says nothing about the object).
Inputs that cannot give a meaningful answer are errors: images under
:data:`MIN_IMAGE_SIDE` pixels a side, objects under :data:`MIN_OBJECT_SIDE`. Inputs that work
but probably not as meant give an :class:`InputWarning`, also listed in
``PreparedImage.warnings`` (and ``pose.json``): a mask covering almost the whole image (a photo
without mask or box, or an inverted mask), an object under :data:`SMALL_OBJECT_SIDE` pixels.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import torch

from nope_pl.errors import NopeError, NopeWarning

__all__ = [
    "DEFAULT_MARGIN",
    "BBox",
    "InputError",
    "InputWarning",
    "PreparedImage",
    "bbox_from_mask",
    "load_image",
    "parse_bbox",
    "prepare_image",
    "read_image",
    "read_mask",
    "square_crop_box",
]

#: Extra context on each side of the object's box, as a fraction of the box's longer side.
DEFAULT_MARGIN = 0.14

BBox = tuple[int, int, int, int]  # (x_min, y_min, x_max, y_max) pixels, max exclusive


class InputError(NopeError):
    """An input image, mask, box or pose is unusable; the message names the file or argument."""


@dataclass
class PreparedImage:
    """One image cropped and resized for the model."""

    image: torch.Tensor  # (3, S, S) RGB in [0, 1], composited over black
    mask: torch.Tensor  # (1, S, S) float {0, 1}
    bbox: BBox  # object box in the source image
    crop_box: BBox  # square crop in the source image (may extend past its border)
    source_size: tuple[int, int]  # (W, H) of the source image
    source: str  # file name or description, for messages and pose.json
    warnings: list[str] = field(default_factory=list)  # accepted, but probably not as meant

    @property
    def image_size(self) -> int:
        return self.image.shape[-1]


def _to_uint8(image: np.ndarray) -> np.ndarray:
    if image.dtype == np.uint8:
        return image
    if np.issubdtype(image.dtype, np.integer):
        return (image / np.iinfo(image.dtype).max * 255).round().astype(np.uint8)
    return (np.clip(image, 0.0, 1.0) * 255).round().astype(np.uint8)


def _imread_uint8(path: str | Path, name: str) -> np.ndarray:
    """The file's pixels as OpenCV reads them (BGR order, alpha kept), 8 bits; a missing or
    unreadable file is an InputError naming ``name`` and the path."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{name} {path}: file not found")
    pixels = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if pixels is None:
        raise InputError(f"{name} {path}: not a readable image")
    return _to_uint8(pixels)


def read_image(path: str | Path, name: str = "image") -> np.ndarray:
    """Read an image file as (H, W, 3) RGB or (H, W, 4) RGBA uint8.

    Args:
        path: any format OpenCV reads (PNG, JPEG, ...); 16-bit images are scaled to 8 bits.
        name: the argument the path came from (e.g. ``--ref``), used in error messages.
    """
    image = _imread_uint8(path, name)
    if image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2RGBA)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def read_mask(path: str | Path, name: str = "mask") -> np.ndarray:
    """Read a mask file as (H, W) bool (object = True).

    Grey or RGB: any channel > 127. RGBA: the alpha channel when it varies; when it is uniform
    (all opaque, as in common public example sets that keep the object in the colour
    channels), the colour channels, since a uniform alpha says nothing about the object.
    """
    mask = _imread_uint8(path, name)
    if mask.ndim == 3:
        if mask.shape[2] == 4 and mask[..., 3].min() != mask[..., 3].max():
            mask = mask[..., 3]
        else:
            mask = mask[..., :3].max(axis=2)
    return mask > 127


#: below this side (pixels) an image holds too little to estimate anything: an error
MIN_IMAGE_SIDE = 8
#: an object box with a side below this (pixels) is an error; below SMALL_OBJECT_SIDE a warning
MIN_OBJECT_SIDE = 4
SMALL_OBJECT_SIDE = 16
#: a mask covering more than this share of the image is suspicious (inverted, or no mask at all)
FULL_MASK_FRACTION = 0.95


class InputWarning(NopeWarning):
    """An image or mask that works but probably not as the user meant (printed as one line)."""


def _input_warnings(alpha: np.ndarray, bbox: BBox, what: str, name: str) -> list[str]:
    """Why an accepted input may give a meaningless answer (each also a warnings.warn)."""
    H, W = alpha.shape
    found = []
    covered = float((alpha > 0.5).mean())
    if covered > FULL_MASK_FRACTION:
        found.append(
            f"{what}: the object covers {100 * covered:.0f}% of the image; if it is a photo "
            "with background, give the object's mask (--*-mask) or box (--*-bbox)"
        )
    side = min(bbox[2] - bbox[0], bbox[3] - bbox[1])
    if side < SMALL_OBJECT_SIDE:
        found.append(f"{name}: the object is only {bbox[2] - bbox[0]}x{bbox[3] - bbox[1]} pixels; "
                     "the estimate rests on very little detail")
    for message in found:
        warnings.warn(message, InputWarning, stacklevel=3)
    return found


def parse_bbox(value: str | Sequence[float], name: str = "bbox") -> BBox:
    """``"x_min,y_min,x_max,y_max"`` (or a sequence of 4 numbers) -> integer box (rounded)."""
    parts = value.replace(" ", "").split(",") if isinstance(value, str) else list(value)
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        numbers = []
    if len(numbers) != 4 or not all(np.isfinite(numbers)):
        raise InputError(f"{name} {value!r}: expected four numbers x_min,y_min,x_max,y_max")
    x0, y0, x1, y1 = (int(round(v)) for v in numbers)
    if x1 <= x0 or y1 <= y0:
        raise InputError(f"{name} {value!r}: empty box (need x_max > x_min and y_max > y_min)")
    return x0, y0, x1, y1


def bbox_from_mask(mask: np.ndarray) -> BBox | None:
    """Tight box (max exclusive) of the True pixels of an (H, W) mask; None when it is empty."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    return int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1


def square_crop_box(bbox: BBox, margin: float = DEFAULT_MARGIN) -> BBox:
    """Square box centred on ``bbox``, side = longer side of ``bbox`` x ``(1 + 2 * margin)``."""
    x0, y0, x1, y1 = bbox
    side = max(1, int(round(max(x1 - x0, y1 - y0) * (1 + 2 * margin))))
    left = int(round((x0 + x1 - side) / 2))
    top = int(round((y0 + y1 - side) / 2))
    return left, top, left + side, top + side


def _crop_padded(array: np.ndarray, box: BBox) -> np.ndarray:
    """``array[y0:y1, x0:x1]`` with zeros where the box leaves the array."""
    H, W = array.shape[:2]
    x0, y0, x1, y1 = box
    out = np.zeros((y1 - y0, x1 - x0, *array.shape[2:]), dtype=array.dtype)
    sx0, sy0, sx1, sy1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
    if sx1 > sx0 and sy1 > sy0:
        out[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = array[sy0:sy1, sx0:sx1]
    return out


def _resize(array: np.ndarray, size: int) -> np.ndarray:
    if array.shape[0] == size:
        return array
    interp = cv2.INTER_AREA if array.shape[0] > size else cv2.INTER_LINEAR
    return cv2.resize(array, (size, size), interpolation=interp)


def prepare_image(
    image: np.ndarray,
    image_size: int,
    mask: np.ndarray | None = None,
    bbox: BBox | Sequence[float] | str | None = None,
    margin: float | None = DEFAULT_MARGIN,
    name: str = "image",
    mask_name: str = "mask",
    bbox_name: str = "bbox",
) -> PreparedImage:
    """Crop a square around the object, composite it over black, resize to ``image_size``.

    Args:
        image: (H, W, 3) RGB or (H, W, 4) RGBA, uint8 or float in [0, 1].
        image_size: side S of the model's square input.
        mask: (H, W) object mask (bool, or numbers: non-zero = object); overrides the alpha.
        bbox: object box (see the module docstring); default the box of the mask.
        margin: context on each side of the box, as a fraction of its longer side; None keeps
            the whole image (padded to a square), for images already framed like the dataset's.
        name, mask_name, bbox_name: how error messages name the image, mask and box.

    Returns:
        :class:`PreparedImage` with ``image`` (3, S, S) and ``mask`` (1, S, S).
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise InputError(f"{name}: expected an (H, W, 3) or (H, W, 4) image, got {image.shape}")
    if image_size < 1:
        raise ValueError(f"image_size must be positive, got {image_size}")
    H, W = image.shape[:2]
    if min(H, W) < MIN_IMAGE_SIDE:
        raise InputError(f"{name}: the image is {W}x{H} pixels; at least "
                         f"{MIN_IMAGE_SIDE}x{MIN_IMAGE_SIDE} is needed for a meaningful pose")
    rgb = _to_uint8(image[..., :3]).astype(np.float32) / 255.0
    if bbox is not None and not isinstance(bbox, tuple):
        bbox = parse_bbox(bbox, bbox_name)
    if bbox is not None:
        bbox = tuple(int(v) for v in bbox)
        x0, y0, x1, y1 = bbox
        if x1 <= x0 or y1 <= y0:
            raise InputError(f"{bbox_name} {bbox}: empty box")
        if x0 < 0 or y0 < 0 or x1 > W or y1 > H:
            raise InputError(
                f"{bbox_name} {bbox}: outside the image {name} of size {W}x{H} "
                f"(need 0 <= x_min < x_max <= {W} and 0 <= y_min < y_max <= {H})"
            )
    if mask is not None:
        mask = np.asarray(mask)
        if mask.shape[:2] != (H, W):
            raise InputError(
                f"{mask_name}: mask size {mask.shape[1]}x{mask.shape[0]} does not match the "
                f"image {name} size {W}x{H}"
            )
        alpha = _mask_to_alpha(mask)
        what = mask_name
    elif image.shape[2] == 4:
        alpha = _to_uint8(image[..., 3]).astype(np.float32) / 255.0
        what = f"{name} (alpha channel)"
    elif bbox is not None:
        alpha = np.zeros((H, W), np.float32)
        alpha[bbox[1] : bbox[3], bbox[0] : bbox[2]] = 1.0
        what = bbox_name
    else:
        alpha = (rgb.max(axis=2) > 0).astype(np.float32)
        what = f"{name} (non-black pixels; no alpha, mask or box given)"
    if bbox is None:
        bbox = bbox_from_mask(alpha > 0.5)
        if bbox is None:
            raise InputError(f"{what}: the object mask is empty (no object pixel)")
    elif not (alpha[bbox[1] : bbox[3], bbox[0] : bbox[2]] > 0.5).any():
        raise InputError(f"{what}: the object mask is empty inside {bbox_name} {bbox}")
    if min(bbox[2] - bbox[0], bbox[3] - bbox[1]) < MIN_OBJECT_SIDE:
        raise InputError(f"{what}: the object is {bbox[2] - bbox[0]}x{bbox[3] - bbox[1]} pixels; at "
                         f"least {MIN_OBJECT_SIDE} pixels a side is needed for a meaningful pose")
    notes = _input_warnings(alpha, bbox, what, name)
    if margin is None:  # the whole image, padded to a square (images framed like renders)
        side = max(W, H)
        crop_box = (
            (W - side) // 2,
            (H - side) // 2,
            (W - side) // 2 + side,
            (H - side) // 2 + side,
        )
    else:
        crop_box = square_crop_box(bbox, margin)
    premultiplied = np.dstack([rgb * alpha[..., None], alpha])  # composite over black
    crop = _resize(_crop_padded(premultiplied, crop_box), image_size)  # (S, S, 4)
    t = torch.from_numpy(np.ascontiguousarray(crop)).permute(2, 0, 1).float()
    return PreparedImage(
        image=t[:3].clamp(0.0, 1.0),
        mask=(t[3:4] > 0.5).float(),
        bbox=bbox,
        crop_box=crop_box,
        source_size=(W, H),
        source=name,
        warnings=notes,
    )


def _mask_to_alpha(mask: np.ndarray) -> np.ndarray:
    """(H, W) float {0, 1}: bool as is, integers > 127 (or > 0 for 0/1 masks), floats > 0.5."""
    if mask.dtype == bool:
        return mask.astype(np.float32)
    if np.issubdtype(mask.dtype, np.integer):
        return (mask > (127 if mask.max() > 1 else 0)).astype(np.float32)
    return (mask > 0.5).astype(np.float32)


def load_image(
    path: str | Path,
    image_size: int,
    mask_path: str | Path | None = None,
    bbox: BBox | Sequence[float] | str | None = None,
    margin: float | None = DEFAULT_MARGIN,
    name: str = "image",
) -> PreparedImage:
    """:func:`prepare_image` on files: an image (RGBA, or RGB with a mask file and/or a box).

    Error messages name the file and the argument (``name``, ``name-mask``, ``name-bbox``):
    with ``name="--ref"`` a bad mask is reported as ``--ref-mask <file>: ...``.
    """
    image = read_image(path, name)
    mask = None if mask_path is None else read_mask(mask_path, f"{name}-mask")
    prepared = prepare_image(
        image,
        image_size,
        mask=mask,
        bbox=bbox,
        margin=margin,
        name=f"{name} {Path(path)}",
        mask_name=f"{name}-mask {mask_path}",
        bbox_name=f"{name}-bbox",
    )
    prepared.source = str(path)
    return prepared


class ImageFiles:
    """``load`` for an estimator that has an ``image_size`` and a crop ``margin``."""

    image_size: int
    margin: float | None

    def load(
        self,
        path: str | Path,
        mask_path: str | Path | None = None,
        bbox: BBox | str | None = None,
        name: str = "image",
    ) -> PreparedImage:
        """Read, crop and resize an image file for this estimator (:func:`load_image`)."""
        return load_image(path, self.image_size, mask_path, bbox, self.margin, name)
