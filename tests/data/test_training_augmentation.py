"""Training-time augmentation and extra training roots of ``PairDataModule``.

- :class:`PhotoAugmentation` changes appearance only: black stays black outside the object
  (or its fringe), values stay in [0, 1], the exposure gain is what it says;
- ``augment_sides="reference"`` leaves the query (the U-Net's target) untouched and drops the
  reference's cached latent, so the model encodes the augmented pixels;
- ``augment`` without pixels is refused (it would silently never run);
- ``extra_train_roots`` adds another dataset's train pairs, and a missing one is named.
"""

import pytest
import torch

from nope_pl.data.augment import PhotoAugmentation
from nope_pl.data.batch import collate_pairs
from nope_pl.data.datamodule import PairDataModule
from nope_pl.data.dataset import DatasetError
from tests.fake_data import write_fake_split


def _objects(n: int = 4, size: int = 16) -> torch.Tensor:
    g = torch.Generator().manual_seed(0)
    images = torch.zeros(n, 3, size, size)
    images[:, :, 4:12, 5:11] = 0.2 + 0.6 * torch.rand(n, 3, 8, 6, generator=g)
    return images


def test_photo_augmentation_changes_appearance_not_geometry():
    images = _objects()
    torch.manual_seed(0)
    aug = PhotoAugmentation(p_exposure=1, p_fringe=1, fringe_px=2, p_blur=1, p_noise=1, p_jitter=1)
    out = aug(images)
    assert out.shape == images.shape and 0 <= out.min() and out.max() <= 1
    support = images.amax(1) > 0
    grown = torch.zeros_like(support)
    grown[:, 2:14, 3:13] = True  # the object's box dilated by the largest fringe
    assert torch.all(out.amax(1)[~grown] == 0), "pixels beyond the fringe must stay black"
    assert not torch.equal(out, images)


def test_exposure_only_is_a_gain_in_the_given_range():
    images = _objects(8)
    torch.manual_seed(1)
    aug = PhotoAugmentation(p_exposure=1, exposure=(0.5, 0.5), p_fringe=0, p_blur=0, p_noise=0, p_jitter=0)
    torch.testing.assert_close(aug(images), images * 0.5)
    none = PhotoAugmentation(p_exposure=0, p_fringe=0, p_blur=0, p_noise=0, p_jitter=0)
    torch.testing.assert_close(none(images), images)


@pytest.mark.parametrize("kwargs, match", [
    ({"p_fringe": 1.5}, "p_fringe"), ({"exposure": (2.0, 1.0)}, "exposure"), ({"fringe_px": 0}, "fringe_px"),
])
def test_bad_augmentation_arguments_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PhotoAugmentation(**kwargs)


class _Plus(torch.nn.Module):
    def forward(self, x):
        return (x + 0.25).clamp(0, 1)


class _Trainer:  # what on_after_batch_transfer reads of a trainer
    training = True


def _train_batch(dm: PairDataModule):
    dm.setup("fit")
    dm.latents["train"] = torch.zeros(len(dm.splits["train"]), 10, 2, 2, 2)  # as if cached
    dataset = dm.train_dataset()
    return collate_pairs([dataset[i] for i in range(4)])


@pytest.mark.parametrize("sides", ["reference", "both"])
def test_augment_sides(fake_dataset, sides):
    dm = PairDataModule(root=str(fake_dataset), image_size=16, augment=_Plus(), augment_sides=sides)
    batch = _train_batch(dm)
    assert batch.ref_latent is not None and batch.query_latent is not None
    # the query's pixels are read only when they are augmented (else its cached latent serves)
    assert (batch.query_image is None) == (sides == "reference")
    ref = batch.ref_image.clone()
    query = None if batch.query_image is None else batch.query_image.clone()
    dm.trainer = _Trainer()
    out = dm.on_after_batch_transfer(batch, 0)
    torch.testing.assert_close(out.ref_image, (ref + 0.25).clamp(0, 1))
    assert out.ref_latent is None  # re-encoded from the augmented pixels
    if sides == "reference":
        assert out.query_image is None and out.query_latent is not None
    else:
        assert out.query_latent is None and not torch.equal(out.query_image, query)


def test_augment_needs_pixels_and_known_sides(fake_dataset):
    with pytest.raises(ValueError, match="serve_images"):
        PairDataModule(root=str(fake_dataset), augment=_Plus(), serve_images=False)
    with pytest.raises(ValueError, match="augment_sides"):
        PairDataModule(root=str(fake_dataset), augment=_Plus(), augment_sides="query")


def test_extra_train_roots_join_the_training_pairs(fake_dataset, tmp_path):
    extra = tmp_path / "real"
    write_fake_split(extra, "train", [("n00000001", "duck"), ("n00000001", "duck")], seed=3)
    base = PairDataModule(root=str(fake_dataset), image_size=16)
    base.setup("fit")
    dm = PairDataModule(root=str(fake_dataset), image_size=16, extra_train_roots=[str(extra)])
    dm.setup("fit")
    assert len(dm.train_dataset()) == len(base.train_dataset()) + 2 * 90
    assert "duck" in dm.category_names
    last = dm.train_dataset()[len(dm.train_dataset()) - 1]
    assert dm.category_names[int(last.category_idx)] == "duck"
    dm_test = PairDataModule(root=str(fake_dataset), image_size=16, extra_train_roots=[str(extra)])
    dm_test.setup("test")  # evaluation never reads the extra roots
    assert all("@" not in k for k in dm_test.splits)
    missing = PairDataModule(root=str(fake_dataset), image_size=16, extra_train_roots=[str(tmp_path / "none")])
    with pytest.raises(DatasetError, match="extra_train_roots: .*none/train has no dataset"):
        missing.setup("fit")
