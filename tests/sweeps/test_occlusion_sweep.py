"""`python -m nope_pl sweep occlusion` end to end on tiny checkpoints of NOPE and PIZZA."""

import json

import lightning.pytorch as pl
from fake_data import tiny_unet_config, write_tiny_autoencoder

from nope_pl.cli import main
from nope_pl.data.datamodule import PairDataModule
from nope_pl.inference.checkpoint import load_pose_module
from nope_pl.lit.nope import NopeModule
from nope_pl.lit.pizza import PizzaModule


def _checkpoint(model, dm, path):
    trainer = pl.Trainer(max_steps=2, logger=False, enable_progress_bar=False,
                         enable_checkpointing=False, limit_val_batches=0, enable_model_summary=False)
    trainer.fit(model, dm)
    trainer.save_checkpoint(path)
    return path


def test_sweep_runs_end_to_end_and_writes_table2(fake_dataset, tmp_path):
    ae = write_tiny_autoencoder(tmp_path / "ae")
    nope = _checkpoint(
        NopeModule(unet=tiny_unet_config(), encoder=str(ae), test_template_level=0),
        PairDataModule(root=str(fake_dataset), image_size=16, batch_size=8, serve_images=False),
        tmp_path / "nope.ckpt",
    )
    pizza = _checkpoint(
        PizzaModule(hidden_dims=(32,)),
        PairDataModule(root=str(fake_dataset), image_size=16, batch_size=8),
        tmp_path / "pizza.ckpt",
    )
    assert isinstance(load_pose_module(str(pizza)), PizzaModule)
    out = tmp_path / "sweep"
    rc = main(["sweep", "occlusion", "--ckpt", str(nope), "--ckpt", str(pizza),
               "--name", "NOPE", "--name", "PIZZA", "--ratios", "0", "0.25", "--out", str(out)])
    assert rc == 0
    data = json.loads((out / "occlusion.json").read_text())
    assert set(data["models"]) == {"NOPE", "PIZZA"} and set(data["models"]["NOPE"]) == {"0", "0.25"}
    for name in ("NOPE", "PIZZA"):
        for r in ("0", "0.25"):
            assert 0.0 <= data["models"][name][r]["acc30"] <= 100.0
    assert (out / "occlusion.png").stat().st_size > 1000
    assert "| NOPE | acc30 |" in (out / "occlusion.md").read_text()
    assert (out / "occlusion.csv").read_text().startswith("model,metric,0,0.25")
    assert not (out / "partial").exists()  # the per-batch progress is cleared once written
