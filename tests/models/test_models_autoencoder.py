"""Embedded-encoder training: ImageDataModule, AutoencoderModule, ExportAutoencoder."""

import json

import lightning.pytorch as pl
import torch

from nope_pl.data.images import ImageDataModule
from nope_pl.lit.autoencoder import AutoencoderModule, ExportAutoencoder, psnr
from nope_pl.models.encoder import FrozenEncoder

TINY = dict(block_out_channels=(8, 16), norm_num_groups=8, mid_block_add_attention=False)


def test_image_datamodule_composites_over_black(fake_dataset):
    dm = ImageDataModule(root=str(fake_dataset), image_size=16, batch_size=8)
    dm.prepare_data()
    dm.setup("fit")
    assert len(dm.datasets["train"]) == 4 * 10  # 4 objects x (5 ref + 5 query) views
    assert dm.val_names == ["novel_instances", "unseen"]
    images = next(iter(dm.train_dataloader()))
    assert images.shape == (8, 3, 16, 16) and images.dtype == torch.float32
    assert images.min() >= 0 and images.max() <= 1
    assert (images[:, :, 0, 0] == 0).all()  # transparent corner -> black
    assert [len(loader.dataset) for loader in dm.val_dataloader()] == [20, 20]


def test_psnr_known_value():
    a = torch.zeros(1, 3, 4, 4)
    assert psnr(a + 0.1, a).item() == torch.tensor(20.0).item()


def test_loss_decreases_on_random_images():
    torch.manual_seed(0)
    module = AutoencoderModule(**TINY, lr=3e-3, warmup_steps=1)
    # smooth random images (white noise is incompressible: nothing to learn in a few steps)
    images = torch.nn.functional.interpolate(torch.rand(4, 3, 4, 4), size=16, mode="bilinear")
    optimizer = torch.optim.AdamW(module.parameters(), lr=3e-3)
    first = module.losses(images, sample=False)["loss"].item()
    for _ in range(8):
        loss = module.losses(images, sample=True)["loss"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert module.losses(images, sample=False)["loss"].item() < 0.8 * first


def test_fit_and_export_loads_as_frozen_encoder(fake_dataset, tmp_path):
    torch.manual_seed(0)
    dm = ImageDataModule(root=str(fake_dataset), image_size=16, batch_size=8, val_batch_size=20)
    module = AutoencoderModule(**TINY, warmup_steps=2)
    trainer = pl.Trainer(
        max_epochs=2,
        limit_train_batches=2,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        num_sanity_val_steps=0,
        default_root_dir=tmp_path,
        callbacks=[ExportAutoencoder(dirpath=str(tmp_path / "export"), dtype="float16")],
    )
    trainer.fit(module, datamodule=dm)
    assert "val_unseen/psnr" in trainer.callback_metrics
    info = json.loads((tmp_path / "export" / "export_info.json").read_text())
    encoder = FrozenEncoder(str(tmp_path / "export"))
    assert encoder.scaling_factor == info["scaling_factor"] != 1.0
    assert encoder.vae.dtype == torch.float32  # stored as float16, computed in float32
    # scaling by 1 / std makes the training latents unit-variance
    dm.setup("fit")
    images = torch.stack([dm.datasets["train"][i] for i in range(len(dm.datasets["train"]))])
    assert abs(encoder.encode(images).std().item() - 1.0) < 0.05
