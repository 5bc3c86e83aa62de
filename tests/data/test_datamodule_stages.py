"""`test` / `validate` / `predict` need only the evaluation splits: a shipped model is tested
on a dataset that has no training split, and nothing of a training split is encoded."""

import shutil

import pytest

from nope_pl.data.datamodule import PairDataModule
from nope_pl.data.dataset import DatasetError


def test_evaluation_stages_need_only_the_evaluation_splits(fake_dataset):
    shutil.rmtree(fake_dataset / "train")
    for stage in ("test", "validate", "predict"):
        dm = PairDataModule(root=str(fake_dataset), image_size=16, serve_images=False)
        dm.setup(stage)
        assert set(dm.splits) == {"novel_instances", "unseen"}, stage
    with pytest.raises(DatasetError, match="train"):
        PairDataModule(root=str(fake_dataset), image_size=16).setup("fit")
