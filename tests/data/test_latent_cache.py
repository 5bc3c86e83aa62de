"""The latent cache is hit on the second run and invalidated by new data or a new encoder."""

import cv2
import numpy as np
import torch
from fake_data import FakeEncoder

from nope_pl.data.dataset import read_split
from nope_pl.data.latent_cache import LatentCache


def test_second_run_hits_the_cache(fake_dataset, tmp_path):
    split = read_split(fake_dataset, "unseen")
    encoder = FakeEncoder()
    first = LatentCache(tmp_path / "c").get_or_compute(split, encoder, 16)
    assert first.shape == (len(split), 10, 4, 4, 4) and encoder.calls > 0
    calls = encoder.calls
    cache = LatentCache(tmp_path / "c")  # a new run: a new cache object, same directory
    second = cache.get_or_compute(split, encoder, 16)
    assert (cache.hits, cache.misses, encoder.calls) == (1, 0, calls)
    torch.testing.assert_close(first, second)


def test_new_encoder_weights_invalidate(fake_dataset, tmp_path):
    split = read_split(fake_dataset, "unseen")
    LatentCache(tmp_path / "c").get_or_compute(split, FakeEncoder("v1"), 16)
    cache = LatentCache(tmp_path / "c")
    cache.get_or_compute(split, FakeEncoder("v2"), 16)
    assert (cache.hits, cache.misses) == (0, 1)


def test_changed_image_invalidates(fake_dataset, tmp_path):
    LatentCache(tmp_path / "c").get_or_compute(read_split(fake_dataset, "unseen"), FakeEncoder(), 16)
    path = fake_dataset / "unseen" / "images" / "000000" / "000000_ref.png"
    cv2.imwrite(str(path), np.full((16, 16, 4), 255, np.uint8))
    cache = LatentCache(tmp_path / "c")
    cache.get_or_compute(read_split(fake_dataset, "unseen"), FakeEncoder(), 16)
    assert (cache.hits, cache.misses) == (0, 1)
