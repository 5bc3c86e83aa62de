"""LightningDataModule over (reference, query) pairs of the dataset layout."""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

import lightning.pytorch as pl
import torch
from torch import nn
from torch.utils.data import ConcatDataset, DataLoader

from nope_pl.data.batch import PairBatch, collate_pairs
from nope_pl.data.dataset import (
    AUGMENT_SIDES,
    DatasetError,
    EvalPairDataset,
    SplitIndex,
    TrainPairDataset,
    check_hard_pairs,
    read_split,
    split_exists,
)
from nope_pl.data.latent_cache import AugmentedCopy, ImageEncoder, LatentCache
from nope_pl.data.samplers import (
    ContiguousDistributedSampler,
    ResumableDataLoader,
    ResumableShuffleSampler,
)

__all__ = ["HELD_OUT", "RenderSpec", "PairDataModule", "ensure_dataset"]

log = logging.getLogger(__name__)


@dataclass
class RenderSpec:
    """How ``prepare_data`` renders the dataset when it is missing (``python -m nope_pl render``)."""

    objects_per_category: dict[str, int] = field(
        default_factory=lambda: {"train": 40, "novel_instances": 4, "unseen": 5}
    )
    image_size: int = 64  # rendered resolution (px): the CPU models' input size, not render's RENDER_IMAGE_SIZE
    seed: int = 0
    workers: int = 2
    train_categories: str = "protocol"  # or "all" (nope_pl.render.render_dataset)


def ensure_dataset(root: Path, splits: list[str], render: RenderSpec | None) -> None:
    """Render the dataset at ``root`` when any of ``splits`` is missing (``prepare_data``)."""
    missing = [s for s in splits if not split_exists(root, s)]
    if not missing:
        return
    if render is None:
        raise DatasetError(
            f"{root}: split(s) {missing} not found and no `render:` spec given "
            f"(render them with `python -m nope_pl render --out {root}`)"
        )
    from nope_pl.render import render_dataset

    log.info("rendering dataset %s (missing splits %s)", root, missing)
    render_dataset(
        root,
        objects_per_category=render.objects_per_category,
        image_size=render.image_size,
        seed=render.seed,
        workers=render.workers,
        train_categories=render.train_categories,
    )


#: the evaluation split of ``PairDataModule.hold_out_categories``: training-split objects of
#: categories left out of training (not a folder on disk)
HELD_OUT = "held_out"


class PairDataModule(pl.LightningDataModule):
    """Training pairs from ``train_split``; evaluation sets per split in ``eval_splits``.

    Args:
        root: dataset root holding ``<split>/metaData_shapeNet.json`` (docs/dataset_format.md).
        render: when given and a split is missing, ``prepare_data`` renders the dataset.
        image_size: images are resized to this square size (None: as stored).
        train_split: split of training pairs (all 90 ordered view pairs per object).
        eval_splits: validation/test/predict splits, one dataloader each (5 x 5 pairs/object).
        batch_size / eval_batch_size: pairs per batch; eval batches of 25 * k keep the pairs of
            one object together.
        serve_images: load pixels (PIZZA, augmentation, occlusion); latents, once attached by
            the model (:meth:`attach_latents`), are served as well.
        augment: augmentation of training images (kornia; e.g.
            :class:`~nope_pl.data.augment.AppearanceAugmentation`,
            :class:`~nope_pl.data.augment.PhotoAugmentation`), None for none. Needs
            ``serve_images``; an augmented image's cached latent is dropped, so the model
            encodes the augmented pixels.
        augment_sides: ``both`` (reference and query images of a pair) or ``reference`` (the
            query, whose latent is the U-Net's target, stays clean; with cached latents its
            pixels are then not read at all).
        augment_copies: K > 0 augments every TRAINING view K times once, encodes and caches
            the K copies, and trains on cached latents only (``serve_images: false``): each
            side ``augment_sides`` names of each pair is the clean latent or one of the K
            copies, a fixed choice per pair (so a resumed run sees the same). The
            augmentation's random draws are then K per view instead of one per step, at the
            cost of one encoding of the training views per copy instead of two encodings per
            step. 0 (default): ``augment`` works on served pixels at every step.
        latent_cache_dir: where encoded latents are kept (default ``<root>/.latents``).
        max_train_objects: keep only the first objects of the train split (debugging).
        extra_train_roots: more dataset roots whose ``train_split`` joins the training pairs
            (e.g. a render of real meshes: ``render --source folder --train-categories all``);
            they are not rendered on demand, and are not evaluated.
        hold_out_categories: training categories left out of training (also from the extra
            roots) and evaluated instead as the split ``held_out`` (appended to
            ``eval_splits``): a development split for generalisation to NEW categories that
            never touches the benchmark's unseen categories.
        hold_out_objects: how many objects of each held-out category ``held_out`` evaluates
            (the first ones of the train split; 5 x 5 pairs each).
        hard_pair_min_deg / hard_pair_repeat: over-sample the training pairs whose relative
            rotation is at least ``hard_pair_min_deg`` degrees (each appears
            ``hard_pair_repeat`` times per epoch); None: every pair once.
    """

    def __init__(
        self,
        root: str = "data/quickstart",
        render: RenderSpec | None = None,
        image_size: int | None = 64,
        train_split: str = "train",
        eval_splits: list[str] = ["novel_instances", "unseen"],  # noqa: B006 (jsonargparse)
        batch_size: int = 64,
        eval_batch_size: int = 100,
        num_workers: int = 0,
        serve_images: bool = True,
        augment: nn.Module | None = None,
        augment_sides: str = "both",
        augment_copies: int = 0,
        latent_cache_dir: str | None = None,
        max_train_objects: int | None = None,
        extra_train_roots: list[str] = [],  # noqa: B006 (jsonargparse)
        hold_out_categories: list[str] = [],  # noqa: B006 (jsonargparse)
        hold_out_objects: int = 50,
        hard_pair_min_deg: float | None = None,
        hard_pair_repeat: int = 2,
    ) -> None:
        super().__init__()
        # stored in checkpoints: `pose` reads the training image size from there
        self.save_hyperparameters(ignore=["augment"])
        self.root = Path(root)
        self.render = render
        self.image_size = image_size
        self.train_split = train_split
        self.eval_splits = list(eval_splits)
        self.hold_out_categories = list(dict.fromkeys(hold_out_categories))
        if self.hold_out_categories and HELD_OUT not in self.eval_splits:
            self.eval_splits.append(HELD_OUT)
        if HELD_OUT in self.eval_splits and not self.hold_out_categories:
            raise ValueError(f"data.eval_splits names {HELD_OUT!r} but data.hold_out_categories "
                             "is empty: say which training categories to hold out")
        if hold_out_objects < 1:
            raise ValueError(f"data.hold_out_objects {hold_out_objects}: at least 1")
        self.hold_out_objects = int(hold_out_objects)
        check_hard_pairs(hard_pair_min_deg, hard_pair_repeat, prefix="data.")  # before setup
        self.hard_pairs = {"hard_pair_min_deg": hard_pair_min_deg, "hard_pair_repeat": int(hard_pair_repeat)}
        self.batch_size = batch_size
        self.eval_batch_size = eval_batch_size
        self.num_workers = num_workers
        self.serve_images = serve_images
        if augment_copies < 0:
            raise ValueError(f"data.augment_copies {augment_copies}: 0 or more")
        if augment_copies and augment is None:
            raise ValueError(f"data.augment_copies {augment_copies} needs data.augment (the "
                             "augmentation its copies are made with)")
        if augment_copies and serve_images:
            raise ValueError(f"data.augment_copies {augment_copies} trains on cached latents: set "
                             "data.serve_images: false (or augment_copies: 0 to augment served pixels)")
        if augment is not None and not serve_images and not augment_copies:
            raise ValueError("data.augment needs data.serve_images: true (augmentation works on "
                             "pixels; with cached latents only it would never run) or "
                             "data.augment_copies > 0 (augmented copies encoded once)")
        if augment_sides not in AUGMENT_SIDES:
            raise ValueError(f"data.augment_sides {augment_sides!r}: one of {', '.join(AUGMENT_SIDES)}")
        self.augment = augment
        self.augment_sides = augment_sides
        self.augment_copies = int(augment_copies)
        self.latent_cache = LatentCache(latent_cache_dir or self.root / ".latents")
        self.max_train_objects = max_train_objects
        self.extra_train_roots = [Path(r) for r in extra_train_roots]
        self.splits: dict[str, SplitIndex] = {}
        self.latents: dict[str, torch.Tensor] = {}
        self.mirror_latents: dict[str, torch.Tensor] = {}  # attach_latents(mirrored=True)
        self.copy_latents: dict[str, list[torch.Tensor]] = {}  # training keys: augment_copies
        self.category_names: list[str] = []

    # ------------------------------------------------------------------ preparation
    @property
    def all_splits(self) -> list[str]:
        return list(dict.fromkeys([self.train_split, *self.eval_splits]))

    def _needed_splits(self, stage: str | None = None) -> list[str]:
        """The splits a run needs: ``test`` / ``validate`` / ``predict`` only the evaluation
        splits (so testing a shipped model renders and encodes no training data)."""
        if stage is None and self.trainer is not None and self.trainer.state.fn is not None:
            stage = self.trainer.state.fn.value
        names = (self.eval_splits if stage in ("test", "validate", "predict")
                 else self.all_splits)
        # the held-out objects are the train split's
        return list(dict.fromkeys(self.train_split if n == HELD_OUT else n for n in names))

    def prepare_data(self) -> None:
        ensure_dataset(self.root, self._needed_splits(), self.render)

    def setup(self, stage: str | None = None) -> None:
        if self.splits:
            return
        from nope_pl.data.validate import require_valid_split

        for name in self._needed_splits(stage):
            require_valid_split(self.root, name)  # every problem at once, before any work
            split = read_split(self.root, name)
            if name == self.train_split and self.max_train_objects is not None:
                split = SplitIndex(
                    split.root, split.name, split.records[: self.max_train_objects],
                    split.T_cam_obj[: self.max_train_objects],
                    None if split.K is None else split.K[: self.max_train_objects],
                )
            self.splits[name] = split
        if self.train_split in self._needed_splits(stage):
            for key, root in self._extra_train_keys():
                if not split_exists(root, self.train_split):
                    raise DatasetError(
                        f"extra_train_roots: {root / self.train_split} has no dataset (render it "
                        f"first, e.g. `python -m nope_pl render --out {root} --source folder ...`)")
                require_valid_split(root, self.train_split)
                self.splits[key] = read_split(root, self.train_split)
        names: list[str] = []
        for split in self.splits.values():
            names += split.category_names
        self.category_names = list(dict.fromkeys(names))
        self._check_hold_out()

    def _check_hold_out(self) -> None:
        if not self.hold_out_categories:
            return
        train = self.splits[self.train_split]
        unknown = [c for c in self.hold_out_categories if c not in train.category_names]
        if unknown:
            raise ValueError(f"data.hold_out_categories {unknown}: not categories of "
                             f"{train.root} (it has {', '.join(train.category_names)})")
        if not self._object_positions(self.train_split, held_out=False) and not any(
                self._object_positions(key, held_out=False) for key, _ in self._extra_train_keys()):
            raise ValueError(f"data.hold_out_categories {self.hold_out_categories}: every training "
                             "category is held out, nothing is left to train on")

    def _object_positions(self, key: str, held_out: bool) -> list[int]:
        """Positions in split ``key`` of its objects inside (``held_out``) or outside the
        held-out categories; inside, the first ``hold_out_objects`` of each."""
        taken: dict[str, int] = {}
        positions = []
        for i, record in enumerate(self.splits[key].records):
            inside = record.category_name in self.hold_out_categories
            if inside != held_out:
                continue
            if held_out:
                taken[record.category_name] = taken.get(record.category_name, 0) + 1
                if taken[record.category_name] > self.hold_out_objects:
                    continue
            positions.append(i)
        return positions

    def _train_keys(self) -> list[str]:
        """The :attr:`splits` keys of the training pairs: the train split, then each extra root's."""
        return [self.train_split, *(key for key, _ in self._extra_train_keys())]

    def _extra_train_keys(self) -> list[tuple[str, Path]]:
        """(key in :attr:`splits`, root) of each extra training root."""
        return [(f"{self.train_split}@{root}", root) for root in self.extra_train_roots]

    def split_categories(self, split: str) -> list[str]:
        if split == HELD_OUT:
            return [c for c in self.splits[self.train_split].category_names
                    if c in self.hold_out_categories]
        return self.splits[split].category_names

    def category_lookup(self, split: str) -> torch.Tensor:
        """(C,) position in :meth:`split_categories` of each of :attr:`category_names` (the
        batches' ``category_idx``), -1 for a category the split does not count."""
        categories = self.split_categories(split)
        return torch.tensor([categories.index(c) if c in categories else -1
                             for c in self.category_names], dtype=torch.long)

    def eval_dataloader(self, split: str) -> DataLoader:
        """The val/test loader of one of :attr:`eval_splits` (each rank its contiguous share)."""
        if split not in self.eval_splits:
            raise ValueError(f"split {split!r} is not one of eval_splits {self.eval_splits}")
        dataset = self.eval_dataset(split)
        return DataLoader(dataset, batch_size=self.eval_batch_size,
                          sampler=ContiguousDistributedSampler(dataset),
                          num_workers=self.num_workers, collate_fn=collate_pairs)

    def attach_latents(
        self, encoder: ImageEncoder, device: torch.device | str = "cpu", batch_size: int = 64,
        mirrored: bool = False,
    ) -> None:
        """Encode (or load from the cache) every view of every split; batches then carry latents.

        ``mirrored`` also attaches the latents of every view flipped left-right (batches carry
        ``ref_latent_mirror`` and ``query_latent_mirror``), for an elevation head read with the
        mirror average or the mirrored pair's readings (``NopeModule(mirror_pair=True)``).
        ``augment_copies`` attaches the training views' augmented copies as well.
        Under DDP rank 0 encodes and writes the cache while the other ranks wait, then all load.
        """
        train_keys = self._train_keys()
        for name, split in self.splits.items():
            if name not in self.latents:
                self.latents[name] = self._cached(split, encoder, device, batch_size)
            if mirrored and name not in self.mirror_latents:
                self.mirror_latents[name] = self._cached(split, encoder, device, batch_size,
                                                         mirrored=True)
            if self.augment_copies and name in train_keys and name not in self.copy_latents:
                self.copy_latents[name] = [
                    self._cached(split, encoder, device, batch_size,
                                 copy=AugmentedCopy(self.augment, k))
                    for k in range(self.augment_copies)]

    def _cached(self, split: SplitIndex, encoder: ImageEncoder, device, batch_size: int,
                mirrored: bool = False, copy: AugmentedCopy | None = None) -> torch.Tensor:
        """One kind of latents of a split from the cache: rank 0 encodes it when missing, the
        other ranks wait for it, then load it."""
        trainer = self.trainer
        is_zero = trainer is None or trainer.is_global_zero
        latents = None
        if is_zero:
            latents = self.latent_cache.get_or_compute(split, encoder, self.image_size, batch_size,
                                                       device, mirrored=mirrored, copy=copy)
        if trainer is not None:
            trainer.strategy.barrier("latent_cache")
        if not is_zero:
            latents = self.latent_cache.load(
                self.latent_cache.path_for(split, encoder, self.image_size, mirrored, copy))
        return latents

    # ------------------------------------------------------------------ datasets and loaders
    def _dataset(self, name: str, cls, objects: list[int] | None = None, query_images: bool = True,
                 **kwargs):
        return cls(
            self.splits[name],
            self.category_names,
            image_size=self.image_size,
            serve_images=self.serve_images or name not in self.latents,
            latents=self.latents.get(name),
            mirror_latents=self.mirror_latents.get(name),
            objects=objects,
            query_images=query_images,
            **kwargs,
        )

    def _train_part(self, key: str) -> TrainPairDataset:
        objects = self._object_positions(key, held_out=False) if self.hold_out_categories else None
        # references alone augmented: the query's cached latent is the target, its pixels unused
        query_images = not (self.augment is not None and self.augment_sides == "reference"
                            and key in self.latents)
        return self._dataset(key, TrainPairDataset, objects, query_images, **self.hard_pairs,
                             latent_copies=self.copy_latents.get(key), copy_sides=self.augment_sides)

    def train_dataset(self) -> TrainPairDataset | ConcatDataset:
        """The training pairs: the train split, then those of every extra training root
        (without the held-out categories' objects)."""
        parts = [self._train_part(key) for key in self._train_keys()]
        parts = [p for p in parts if len(p)] or parts[:1]
        return ConcatDataset(parts) if len(parts) > 1 else parts[0]

    def eval_dataset(self, name: str) -> EvalPairDataset:
        if name == HELD_OUT:
            return self._dataset(self.train_split, EvalPairDataset,
                                 self._object_positions(self.train_split, held_out=True))
        return self._dataset(name, EvalPairDataset)

    def train_dataloader(self) -> DataLoader:
        """Shuffled pairs in an order that a mid-epoch resume continues exactly
        (:class:`~nope_pl.data.samplers.ResumableDataLoader`)."""
        dataset = self.train_dataset()
        return ResumableDataLoader(
            dataset,
            batch_size=self.batch_size,
            sampler=ResumableShuffleSampler(dataset, seed=int(os.getenv("PL_GLOBAL_SEED", 0))),
            drop_last=True,
            num_workers=self.num_workers,
            collate_fn=collate_pairs,
            persistent_workers=self.num_workers > 0,
            batches_done=self._train_batches_done,
        )

    def _train_batches_done(self) -> int:
        """Training batches processed so far in the current epoch (0 outside ``fit``)."""
        trainer = self.trainer
        if trainer is None:
            return 0
        return int(trainer.fit_loop.epoch_loop.batch_progress.current.processed)

    def _eval_loaders(self) -> list[DataLoader]:
        return [self.eval_dataloader(name) for name in self.eval_splits]

    val_dataloader = _eval_loaders
    test_dataloader = _eval_loaders
    predict_dataloader = _eval_loaders

    def on_after_batch_transfer(self, batch: PairBatch, dataloader_idx: int) -> PairBatch:
        trainer = self.trainer
        training = trainer is not None and trainer.training
        if self.augment is not None and training and not self.augment_copies:
            batch.ref_image, batch.ref_latent = self.augment(batch.ref_image), None
            batch.ref_latent_mirror = None
            if self.augment_sides == "both":
                batch.query_image, batch.query_latent = self.augment(batch.query_image), None
                batch.query_latent_mirror = None
        return batch
