"""Under DDP (2 CPU processes, gloo) the test sets are not padded: Table 1 counts every pair
exactly once, and the figures equal the single-process ones."""

import json
from datetime import timedelta

import lightning.pytorch as pl
import pytest
import torch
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


@pytest.mark.slow
def test_a_two_process_fit_then_test_gives_the_single_process_table1(fake_dataset, tmp_path):
    """A real 2-process CPU (gloo) `fit` of a few steps writes a checkpoint; its Table 1 under
    2-process DDP equals the single-process one."""
    from lightning.pytorch.callbacks import ModelCheckpoint

    from nope_pl.inference.checkpoint import read_checkpoint

    pl.seed_everything(0)
    ae = write_tiny_autoencoder(tmp_path / "ae")
    model = NopeModule(unet=tiny_unet_config(), encoder=str(ae), test_template_level=0,
                       test_settings=["benchmark"], warmup_steps=1)
    dm = PairDataModule(root=str(fake_dataset), image_size=16, batch_size=8, eval_batch_size=15,
                        serve_images=False)
    ckpt_dir = tmp_path / "fit"
    initial = {k: v.clone() for k, v in model.unet.state_dict().items()}
    trainer = pl.Trainer(accelerator="cpu", devices=2, logger=False, enable_progress_bar=False,
                         enable_model_summary=False, max_steps=4, limit_val_batches=0,
                         default_root_dir=ckpt_dir,
                         strategy=DDPStrategy(start_method="spawn", timeout=timedelta(seconds=120)),
                         callbacks=[ModelCheckpoint(dirpath=ckpt_dir, save_last=True, save_top_k=0)])
    trainer.fit(model, dm)
    ckpt = read_checkpoint(ckpt_dir / "last.ckpt")
    assert ckpt.global_step == 4  # 4 optimiser steps, each on 2 x 8 pairs
    trained = ckpt.build(NopeModule)
    assert any(not torch.equal(v, initial[k]) for k, v in trained.unet.state_dict().items())

    def table1(devices, root, **kw):
        dm = PairDataModule(root=str(fake_dataset), image_size=16, eval_batch_size=15,
                            serve_images=False)
        return _test(trained, dm, root, accelerator="cpu", devices=devices, **kw)

    single = table1(1, tmp_path / "single")
    ddp = table1(2, tmp_path / "ddp",
                 strategy=DDPStrategy(start_method="spawn", timeout=timedelta(seconds=120)))
    for split in ("novel_instances", "unseen"):
        assert ddp[split]["overall"]["top1"]["count"] == single[split]["overall"]["top1"]["count"] == 50
        for group, by_k in single[split].items():
            for k, stats in by_k.items():
                assert ddp[split][group][k] == pytest.approx(stats, abs=1e-2), (split, group, k)
