"""Single images of the dataset layout, for training the embedded autoencoder.

Every ``*_ref.png`` and ``*_query.png`` view of a split is one sample: RGBA composited over a
BLACK background -> RGB float (3, H, W) in [0, 1], the same pixels the NOPE pipeline encodes.
Images are decoded once in ``setup`` and kept in memory as uint8 (a 64 px image is 12 KiB).
"""

from __future__ import annotations

import logging
from pathlib import Path

import lightning.pytorch as pl
import torch
from torch.utils.data import DataLoader, Dataset

from nope_pl.data.datamodule import RenderSpec, ensure_dataset
from nope_pl.data.dataset import (
    VIEWS_PER_KIND,
    load_rgba,
    read_split,
    view_image_path,
)

__all__ = ["ImageDataset", "ImageDataModule", "load_split_images"]

log = logging.getLogger(__name__)


def load_split_images(
    root: str | Path, split: str, image_size: int | None = None, max_objects: int | None = None
) -> torch.Tensor:
    """All views of a split as (O * 10, 4, H, W) uint8 RGBA, objects in metadata order.

    Within an object the 10 views are ref 0-4 then query 0-4 (the pair datasets' numbering).
    """
    index = read_split(root, split)
    records = index.records[:max_objects]
    images = [
        torch.from_numpy(load_rgba(view_image_path(index.root, r.idx, v), image_size)).permute(
            2, 0, 1
        )
        for r in records
        for v in range(2 * VIEWS_PER_KIND)
    ]
    return torch.stack(images)


class ImageDataset(Dataset):
    """Images from uint8 RGBA (N, 4, H, W) -> RGB float (3, H, W) in [0, 1] over black."""

    def __init__(self, rgba: torch.Tensor) -> None:
        if rgba.dim() != 4 or rgba.shape[1] != 4 or rgba.dtype != torch.uint8:
            raise ValueError(
                f"expected uint8 RGBA (N, 4, H, W), got {rgba.dtype} {tuple(rgba.shape)}"
            )
        self.rgba = rgba

    def __len__(self) -> int:
        return self.rgba.shape[0]

    def __getitem__(self, i: int) -> torch.Tensor:
        t = self.rgba[i].float() / 255.0
        return t[:3] * t[3:4]  # premultiply = composite over black


class ImageDataModule(pl.LightningDataModule):
    """Views of ``train_split`` for training, one validation dataloader per ``val_splits`` entry.

    Args:
        root: dataset root holding ``<split>/metaData_shapeNet.json`` (docs/dataset_format.md).
        render: when given and a split is missing, ``prepare_data`` renders the dataset
            (``nope_pl.render.render_dataset``) into ``root``.
        image_size: images are resized to this square size (None: as stored).
        train_split: split whose views train the autoencoder (training categories only).
        val_splits: splits reporting reconstruction quality, e.g. novel instances and unseen
            categories; the LightningModule names its metrics after them (:attr:`val_names`).
        batch_size / val_batch_size: images per batch.
        max_train_objects / max_val_objects: keep only the first objects of a split.
        num_workers: DataLoader workers (images are already in memory: 0 is fine).
    """

    def __init__(
        self,
        root: str = "data/encoder_train",
        render: RenderSpec | None = None,
        image_size: int | None = 64,
        train_split: str = "train",
        val_splits: list[str] = ["novel_instances", "unseen"],  # noqa: B006 (jsonargparse)
        batch_size: int = 32,
        val_batch_size: int = 128,
        max_train_objects: int | None = None,
        max_val_objects: int | None = None,
        num_workers: int = 0,
    ) -> None:
        super().__init__()
        self.root = Path(root)
        self.render = render
        self.image_size = image_size
        self.train_split = train_split
        self.val_splits = list(val_splits)
        self.batch_size = batch_size
        self.val_batch_size = val_batch_size
        self.max_train_objects = max_train_objects
        self.max_val_objects = max_val_objects
        self.num_workers = num_workers
        self.datasets: dict[str, ImageDataset] = {}

    @property
    def val_names(self) -> list[str]:
        return list(self.val_splits)

    def prepare_data(self) -> None:
        ensure_dataset(self.root, [self.train_split, *self.val_splits], self.render)

    def setup(self, stage: str | None = None) -> None:
        if self.datasets:
            return
        self.datasets[self.train_split] = ImageDataset(
            load_split_images(self.root, self.train_split, self.image_size, self.max_train_objects)
        )
        for name in self.val_splits:
            self.datasets[name] = ImageDataset(
                load_split_images(self.root, name, self.image_size, self.max_val_objects)
            )
        log.info("images: %s", {k: len(v) for k, v in self.datasets.items()})

    def train_dataloader(self) -> DataLoader:
        return DataLoader(
            self.datasets[self.train_split],
            batch_size=self.batch_size,
            shuffle=True,
            drop_last=True,
            num_workers=self.num_workers,
        )

    def val_dataloader(self) -> list[DataLoader]:
        return [
            DataLoader(
                self.datasets[name], batch_size=self.val_batch_size, num_workers=self.num_workers
            )
            for name in self.val_splits
        ]
