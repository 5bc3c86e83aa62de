"""Augmented copies of the training views, encoded once (``PairDataModule(augment_copies=K)``).

- a copy is the encoder's latent of the augmented pixels, the same whenever it is made (its
  random draws are seeded), different for another index, cached under its own name; the clean
  and mirrored cache names do not change;
- the training pairs are served the clean latent or one of the K copies, the choice fixed per
  pair and side (:func:`copy_choice`) and about uniform; ``augment_sides="reference"`` leaves
  the query's latent clean; evaluation splits have no copies; the batch is not augmented
  again after transfer;
- wrong settings are named.
"""

import pytest
import torch
from fake_data import FakeEncoder

from nope_pl.data.augment import AppearanceAugmentation
from nope_pl.data.batch import collate_pairs
from nope_pl.data.datamodule import PairDataModule
from nope_pl.data.dataset import copy_choice, read_split
from nope_pl.data.latent_cache import AugmentedCopy, LatentCache, encode_split


class _Noise(torch.nn.Module):
    """A random appearance change drawn from the global generator (as kornia's are)."""

    def forward(self, x):
        return (x + 0.1 * torch.rand_like(x)).clamp(0, 1)


def test_a_copy_is_the_latent_of_the_augmented_pixels(fake_dataset, tmp_path):
    split = read_split(fake_dataset, "train")
    encoder = FakeEncoder()
    copy = AugmentedCopy(_Noise(), 0)
    cache = LatentCache(tmp_path / "c")
    first = cache.get_or_compute(split, encoder, 16, batch_size=7, copy=copy)
    again = encode_split(split, encoder, 16, batch_size=7, copy=AugmentedCopy(_Noise(), 0))
    torch.testing.assert_close(first, again)  # seeded: the same copy whenever it is made
    other = encode_split(split, encoder, 16, batch_size=7, copy=AugmentedCopy(_Noise(), 1))
    clean = cache.get_or_compute(split, encoder, 16, batch_size=7)
    assert not torch.equal(first, other) and not torch.equal(first, clean)
    # the noise is in [0, 0.1] on every pixel: so is its pooled latent's shift
    shift = first - clean
    assert shift.shape == clean.shape and shift.min() >= -1e-6 and shift.max() <= 0.1 + 1e-6
    names = {p.name.split("-")[1] for p in (tmp_path / "c").glob("train-*.pt")}
    assert copy.variant.split("-")[0] in names
    state = torch.get_rng_state()
    encode_split(split, encoder, 16, copy=copy)
    assert torch.equal(state, torch.get_rng_state())  # the global generator is left alone


def test_clean_and_mirror_cache_names_are_unchanged(fake_dataset, tmp_path):
    split = read_split(fake_dataset, "unseen")
    cache = LatentCache(tmp_path / "c")
    clean = cache.path_for(split, FakeEncoder(), 16)
    mirror = cache.path_for(split, FakeEncoder(), 16, mirrored=True)
    assert clean.name.count("-") == 1 and mirror.name.startswith("unseen-mirror-")
    copy = cache.path_for(split, FakeEncoder(), 16, copy=AugmentedCopy(AppearanceAugmentation(), 2))
    assert copy.name.startswith("unseen-aug2-") and copy not in (clean, mirror)
    # other augmentation settings, another file
    stronger = cache.path_for(split, FakeEncoder(), 16,
                              copy=AugmentedCopy(AppearanceAugmentation(brightness=0.5), 2))
    assert stronger != copy


def test_copy_choice_is_fixed_and_about_uniform():
    choices = torch.tensor([[copy_choice(i, s, 3) for s in (0, 1)] for i in range(4000)])
    assert choices.min() == 0 and choices.max() == 3
    share = torch.bincount(choices.flatten(), minlength=4).float() / choices.numel()
    assert torch.all((share - 0.25).abs() < 0.02), share
    assert (choices[:, 0] != choices[:, 1]).float().mean() > 0.7  # the two sides independent
    assert [copy_choice(i, 0, 3) for i in range(50)] == choices[:50, 0].tolist()


class _Trainer:  # what the datamodule reads of a trainer
    training = True
    is_global_zero = True

    class strategy:  # noqa: N801
        @staticmethod
        def barrier(name):
            pass


@pytest.mark.parametrize("sides", ["both", "reference"])
def test_training_pairs_serve_the_clean_latent_or_a_copy(fake_dataset, tmp_path, sides):
    dm = PairDataModule(root=str(fake_dataset), image_size=16, serve_images=False,
                        augment=_Noise(), augment_copies=2, augment_sides=sides,
                        latent_cache_dir=str(tmp_path / "c"))
    dm.setup("fit")
    dm.attach_latents(FakeEncoder())
    assert set(dm.copy_latents) == {"train"}  # evaluation splits stay clean
    stores = [dm.latents["train"], *dm.copy_latents["train"]]
    dataset = dm.train_dataset()
    served = {0: set(), 1: set()}
    for i in range(0, len(dataset), 7):
        item = dataset[i]
        obj, v_ref, v_query = (int(x) for x in dataset._pairs[i])
        k_ref = copy_choice(i, 0, 2)
        k_query = copy_choice(i, 1, 2) if sides == "both" else 0
        torch.testing.assert_close(item.ref_latent, stores[k_ref][obj, v_ref])
        torch.testing.assert_close(item.query_latent, stores[k_query][obj, v_query])
        assert item.ref_image is None and item.query_image is None
        served[0].add(k_ref)
        served[1].add(k_query)
    assert served[0] == {0, 1, 2}
    assert served[1] == ({0, 1, 2} if sides == "both" else {0})
    # after transfer the batch is not augmented again (its latents are the augmented ones)
    batch = collate_pairs([dataset[i] for i in range(4)])
    ref = batch.ref_latent.clone()
    dm.trainer = _Trainer()
    out = dm.on_after_batch_transfer(batch, 0)
    torch.testing.assert_close(out.ref_latent, ref)
    # evaluation pairs are clean
    clean = dm.eval_dataset("unseen")[0]
    torch.testing.assert_close(clean.ref_latent, dm.latents["unseen"][0, 0])


@pytest.mark.parametrize("kwargs, match", [
    ({"augment_copies": 2, "serve_images": False}, "needs data.augment"),
    ({"augment_copies": 2, "augment": _Noise()}, "serve_images: false"),
    ({"augment_copies": -1, "augment": _Noise(), "serve_images": False}, "0 or more"),
    ({"augment": _Noise(), "serve_images": False}, "augment_copies > 0"),
])
def test_wrong_copy_settings_are_named(fake_dataset, kwargs, match):
    with pytest.raises(ValueError, match=match):
        PairDataModule(root=str(fake_dataset), **kwargs)
