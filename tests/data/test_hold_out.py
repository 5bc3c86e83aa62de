"""Held-out training categories (``PairDataModule(hold_out_categories=...)``): a development
split for generalisation to new categories that never touches the benchmark's unseen ones.
The held-out categories' objects leave the training pairs and come back as the evaluation
split ``held_out``."""

import lightning.pytorch as pl
import pytest
import torch

from nope_pl.data.datamodule import HELD_OUT, PairDataModule
from tests.fake_data import write_fake_dataset, write_fake_split


def _objects(dataset) -> set[int]:
    return {int(o) for o in dataset._pairs[:, 0]}


@pytest.fixture
def three_categories(tmp_path):
    root = write_fake_dataset(tmp_path / "ds")
    write_fake_split(root, "train", [("02691156", "airplane"), ("03001627", "chair"),
                                     ("04379243", "table")] * 3, 16, 0)
    return root


def test_held_out_categories_leave_training_and_are_evaluated(three_categories):
    dm = PairDataModule(root=str(three_categories), image_size=16, serve_images=False,
                        hold_out_categories=["chair"])
    assert dm.eval_splits == ["novel_instances", "unseen", HELD_OUT]
    dm.setup("fit")
    records = dm.splits["train"].records
    train, held = _objects(dm.train_dataset()), _objects(dm.eval_dataset(HELD_OUT))
    assert {records[i].category_name for i in train} == {"airplane", "table"}
    assert {records[i].category_name for i in held} == {"chair"}
    assert train | held == set(range(len(records))) and not train & held
    assert len(dm.train_dataset()) == 6 * 90  # the 6 objects left, all ordered view pairs
    assert len(dm.eval_dataset(HELD_OUT)) == 3 * 25  # the paper's 5 x 5 pairs per object
    assert dm.split_categories(HELD_OUT) == ["chair"]
    batch = dm.eval_dataset(HELD_OUT)[0]
    assert dm.category_names[int(batch.category_idx)] == "chair"
    # a batch's category_idx (over every category) -> its place in the split's list, -1 outside
    lookup = dm.category_lookup(HELD_OUT).tolist()
    assert lookup == [0 if c == "chair" else -1 for c in dm.category_names]
    assert len(dm.eval_dataloader(HELD_OUT).dataset) == len(dm.eval_dataset(HELD_OUT))
    with pytest.raises(ValueError, match="'train' is not one of eval_splits"):
        dm.eval_dataloader("train")


def test_hold_out_objects_caps_each_category(three_categories):
    dm = PairDataModule(root=str(three_categories), image_size=16, serve_images=False,
                        hold_out_categories=["chair", "table"], hold_out_objects=1)
    dm.setup("fit")
    records = dm.splits["train"].records
    held = sorted(_objects(dm.eval_dataset(HELD_OUT)))
    assert [records[i].category_name for i in held] == ["chair", "table"]  # the first of each
    assert held == [1, 2]


def test_evaluation_stages_read_the_train_split_for_held_out(three_categories):
    dm = PairDataModule(root=str(three_categories), image_size=16, serve_images=False,
                        eval_splits=["novel_instances"], hold_out_categories=["table"])
    dm.setup("test")
    assert set(dm.splits) == {"novel_instances", "train"}
    assert len(dm.eval_dataset(HELD_OUT)) == 3 * 25


@pytest.mark.parametrize("kwargs, message", [
    ({"hold_out_categories": ["sofa"]}, r"\['sofa'\]: not categories of .*train .*airplane"),
    ({"hold_out_categories": ["airplane", "chair", "table"]}, "nothing is left to train on"),
])
def test_bad_hold_out_categories_are_named(three_categories, kwargs, message):
    dm = PairDataModule(root=str(three_categories), image_size=16, serve_images=False, **kwargs)
    with pytest.raises(ValueError, match=message):
        dm.setup("fit")


def test_held_out_split_without_categories_is_an_error(three_categories):
    with pytest.raises(ValueError, match="hold_out_categories is empty"):
        PairDataModule(root=str(three_categories), eval_splits=["unseen", HELD_OUT])
    with pytest.raises(ValueError, match="hold_out_objects 0"):
        PairDataModule(root=str(three_categories), hold_out_categories=["chair"], hold_out_objects=0)


def test_the_elevation_head_reports_its_error_on_held_out_categories(three_categories, tmp_path):
    import json

    from nope_pl.lit.elevation import ElevationModule, ExportElevationHead
    from tests.fake_data import write_tiny_autoencoder

    torch.manual_seed(0)
    dm = PairDataModule(root=str(three_categories), image_size=16, batch_size=8,
                        hold_out_categories=["chair"])
    model = ElevationModule(encoder=str(write_tiny_autoencoder(tmp_path / "ae")), warmup_steps=1,
                            head={"latent_channels": 4, "width": 8})
    trainer = pl.Trainer(max_steps=2, logger=False, enable_progress_bar=False,
                         enable_checkpointing=False, num_sanity_val_steps=0, limit_val_batches=1.0,
                         val_check_interval=2, check_val_every_n_epoch=None,
                         enable_model_summary=False,
                         callbacks=[ExportElevationHead(dirpath=str(tmp_path / "head"))])
    trainer.fit(model, datamodule=dm)
    assert set(model.last_val_mae) == {"novel_instances", "unseen", HELD_OUT}
    assert "val/held_out/elevation_mae_deg" in trainer.callback_metrics
    meta = json.loads((tmp_path / "head" / "elevation_head.json").read_text())
    assert meta["trained_on"]["hold_out_categories"] == ["chair"]  # what the head never saw


def test_nope_validates_on_the_held_out_categories(three_categories, tmp_path):
    from nope_pl.lit.nope import NopeModule
    from tests.fake_data import tiny_unet_config, write_tiny_autoencoder

    torch.manual_seed(0)
    dm = PairDataModule(root=str(three_categories), image_size=16, batch_size=8,
                        eval_batch_size=25, serve_images=False, hold_out_categories=["table"])
    model = NopeModule(unet=tiny_unet_config(), encoder=str(write_tiny_autoencoder(tmp_path / "ae")),
                       warmup_steps=1, test_template_level=0)
    trainer = pl.Trainer(max_steps=2, logger=False, enable_progress_bar=False,
                         enable_checkpointing=False, num_sanity_val_steps=0,
                         val_check_interval=2, check_val_every_n_epoch=None,
                         enable_model_summary=False)
    trainer.fit(model, datamodule=dm)
    assert "val/held_out/loss" in trainer.callback_metrics
    per_split = model.last_val_results["benchmark"]
    assert "held_out" in per_split, per_split.keys()


def test_hard_pairs_reach_the_training_pairs_and_bad_values_name_the_option(three_categories):
    dm = PairDataModule(root=str(three_categories), image_size=16, serve_images=False,
                        hold_out_categories=["chair"], hard_pair_min_deg=90, hard_pair_repeat=2)
    dm.setup("fit")
    train = dm.train_dataset()
    assert len(train) > 6 * 90 and train.hard_pair_min_deg == 90
    assert len(dm.eval_dataset(HELD_OUT)) == 3 * 25  # evaluation pairs are never repeated
    with pytest.raises(ValueError, match="data.hard_pair_min_deg -5"):
        PairDataModule(root=str(three_categories), hard_pair_min_deg=-5)
    with pytest.raises(ValueError, match="data.hard_pair_repeat 0"):
        PairDataModule(root=str(three_categories), hard_pair_min_deg=90, hard_pair_repeat=0)
