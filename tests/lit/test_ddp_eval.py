"""Under DDP (2 CPU processes, gloo) the test sets are not padded: Table 1 counts every pair
exactly once, and the figures equal the single-process ones."""

import json
from datetime import timedelta

import lightning.pytorch as pl
import pytest
from fake_data import tiny_unet_config, write_tiny_autoencoder
from lightning.pytorch.strategies import DDPStrategy

from nope_pl.data.datamodule import PairDataModule
from nope_pl.lit.callbacks import ResultsWriter
from nope_pl.lit.nope import NopeModule


def _test(model, dm, root, **trainer_kwargs):
    trainer = pl.Trainer(logger=False, enable_progress_bar=False, default_root_dir=root,
                         callbacks=[ResultsWriter()], enable_model_summary=False, **trainer_kwargs)
    trainer.test(model, dm)
    return json.loads((root / "results.json").read_text())["settings"]["benchmark"]


@pytest.mark.slow
def test_two_process_test_equals_single_process(fake_dataset, tmp_path):
    pl.seed_everything(0)
    ae = write_tiny_autoencoder(tmp_path / "ae")
    model = NopeModule(unet=tiny_unet_config(), encoder=str(ae), test_template_level=0,
                       test_settings=["benchmark"])
    # 2 objects x 25 pairs = 50 pairs per split; batches of 15 -> uneven shards of 25 / 25 with
    # a ragged last batch on each rank
    dm = PairDataModule(root=str(fake_dataset), image_size=16, eval_batch_size=15, serve_images=False)
    single = _test(model, dm, tmp_path / "single", accelerator="cpu", devices=1)
    dm = PairDataModule(root=str(fake_dataset), image_size=16, eval_batch_size=15, serve_images=False)
    ddp = _test(model, dm, tmp_path / "ddp", accelerator="cpu", devices=2, strategy=DDPStrategy(start_method="spawn", timeout=timedelta(seconds=120)))
    for split in ("novel_instances", "unseen"):
        assert ddp[split]["overall"]["top1"]["count"] == 50  # every pair once, none padded
        assert set(ddp[split]) == set(single[split])
        for group, by_k in single[split].items():
            for k, stats in by_k.items():
                other = ddp[split][group][k]
                assert other["count"] == stats["count"]
                # same pairs, same predictions; only float rounding of differently sized
                # U-Net batches may differ
                assert other == pytest.approx(stats, abs=1e-2), (split, group, k)
