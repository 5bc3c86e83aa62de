"""Encode every image of a split once and keep the latents on disk.

The cache key combines the dataset CONTENT (metadata, poses and every PNG's bytes), the image
size fed to the encoder and the encoder's weight fingerprint, so re-rendering the data or
changing the encoder invalidates it while re-running the same job reuses it.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import torch

from nope_pl.atomic import atomic_path, atomic_write_json
from nope_pl.data.dataset import DatasetError, SplitIndex, load_rgba, rgba_to_tensors
from nope_pl.data.format import (
    METADATA_NAME,
    POSES_NAME,
    VIEWS_PER_KIND,
    object_dir,
    view_image_path,
)
from nope_pl.progress import progress_iter

__all__ = ["AugmentedCopy", "ImageEncoder", "dataset_fingerprint", "encode_split", "LatentCache"]

log = logging.getLogger(__name__)


class ImageEncoder(Protocol):
    """What the cache needs of an encoder (``nope_pl.models.encoder.FrozenEncoder`` is one)."""

    fingerprint: str

    def encode(self, images: torch.Tensor) -> torch.Tensor:  # (B, 3, H, W) [0, 1] -> (B, c, h, w)
        ...


@dataclass(frozen=True)
class AugmentedCopy:
    """Copy ``index`` of a split's views, each augmented once by ``augment`` (an appearance
    augmentation: pixels in, pixels out, geometry unchanged) before it is encoded. The random
    draws are seeded by ``index`` and the batch, so a copy is the same whenever it is made."""

    augment: Callable[[torch.Tensor], torch.Tensor]
    index: int

    @property
    def variant(self) -> str:
        """The copy's name in cache keys: the augmentation's settings (its repr) and the index."""
        settings = hashlib.blake2b(repr(self.augment).encode(), digest_size=4).hexdigest()
        return f"aug{self.index}-{settings}"

    def apply(self, images: torch.Tensor, batch_start: int) -> torch.Tensor:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(1_000_003 * (self.index + 1) + batch_start)
            return self.augment(images)


def dataset_fingerprint(split: SplitIndex) -> str:
    """Content hash of a split: metadata file, every poses.npz and every view PNG."""
    h = hashlib.blake2b(digest_size=16)
    paths = [split.root / METADATA_NAME]
    for record in split.records:
        paths.append(object_dir(split.root, record.idx) / POSES_NAME)
        paths += [view_image_path(split.root, record.idx, v) for v in range(2 * VIEWS_PER_KIND)]
    for path in paths:
        try:
            h.update(path.read_bytes())
        except OSError as e:
            raise DatasetError(f"{path}: cannot be read ({e.strerror or e}); "
                               f"`python -m nope_pl check-data {split.root.parent}` checks the whole "
                               "dataset") from e
    return h.hexdigest()


@torch.inference_mode()
def encode_split(
    split: SplitIndex,
    encoder: ImageEncoder,
    image_size: int | None,
    batch_size: int = 64,
    device: torch.device | str = "cpu",
    dtype: torch.dtype = torch.float32,
    mirrored: bool = False,
    copy: AugmentedCopy | None = None,
) -> torch.Tensor:
    """(O, 10, c, h, w) latents of every view of every object of ``split`` (``mirrored``: of
    every view flipped left-right, what an elevation head read with the mirror average needs;
    ``copy``: of every view augmented once, on the CPU, before it is encoded)."""
    paths = [
        view_image_path(split.root, r.idx, v)
        for r in split.records
        for v in range(2 * VIEWS_PER_KIND)
    ]
    chunks = []
    desc = f"encode {split.name}" + (f" ({copy.variant})" if copy is not None else "")
    for start in progress_iter(range(0, len(paths), batch_size), desc=desc, unit="batch"):
        images = torch.stack(
            [rgba_to_tensors(load_rgba(p, image_size))[0] for p in paths[start : start + batch_size]]
        )
        if mirrored:
            images = images.flip(-1)
        if copy is not None:
            images = copy.apply(images, start)
        chunks.append(encoder.encode(images.to(device)).to("cpu", dtype))
    latents = torch.cat(chunks)
    return latents.reshape(len(split), 2 * VIEWS_PER_KIND, *latents.shape[1:])


class LatentCache:
    """Latents of whole splits stored as ``<cache_dir>/<split>-<key>.pt`` (views flipped
    left-right: ``<split>-mirror-<key>.pt``; augmented copies: ``<split>-aug<k>-<settings>-<key>.pt``)."""

    def __init__(self, cache_dir: str | Path, dtype: torch.dtype = torch.float32) -> None:
        self.cache_dir = Path(cache_dir)
        self.dtype = dtype
        self.hits = 0
        self.misses = 0
        self._fingerprints: dict[Path, str] = {}

    def path_for(self, split: SplitIndex, encoder: ImageEncoder, image_size: int | None,
                 mirrored: bool = False, copy: AugmentedCopy | None = None) -> Path:
        if split.root not in self._fingerprints:
            self._fingerprints[split.root] = dataset_fingerprint(split)
        variants = (["mirror"] if mirrored else []) + ([copy.variant] if copy is not None else [])
        key = hashlib.blake2b(
            "|".join([self._fingerprints[split.root], encoder.fingerprint, str(image_size),
                      str(self.dtype), *variants]).encode(),
            digest_size=8,
        ).hexdigest()
        return self.cache_dir / ("-".join([split.name, *variants, key]) + ".pt")

    def load(self, path: Path) -> torch.Tensor:
        return torch.load(path, map_location="cpu", mmap=True, weights_only=True)

    def get_or_compute(
        self,
        split: SplitIndex,
        encoder: ImageEncoder,
        image_size: int | None,
        batch_size: int = 64,
        device: torch.device | str = "cpu",
        mirrored: bool = False,
        copy: AugmentedCopy | None = None,
    ) -> torch.Tensor:
        path = self.path_for(split, encoder, image_size, mirrored, copy)
        if path.is_file():
            self.hits += 1
            log.info("latent cache hit: %s", path)
            return self.load(path)
        self.misses += 1
        log.info("latent cache miss: encoding split %s -> %s", split.name, path)
        latents = encode_split(split, encoder, image_size, batch_size, device, self.dtype, mirrored, copy)
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:  # an interrupted run never leaves a truncated cache file
            torch.save(latents, tmp)
        # what the file was made from, for `check-data` (nope_pl.data.validate)
        atomic_write_json(path.with_suffix(".json"), {
            "split": split.name, "dataset_fingerprint": self._fingerprints[split.root],
            "encoder": encoder.fingerprint, "image_size": image_size, "dtype": str(self.dtype),
            "shape": list(latents.shape), "mirrored": mirrored,
            "augmented_copy": None if copy is None else copy.variant,
        })
        return latents
