"""On a CUDA machine (scripts/gpu_smoke.sh): the template bank in bf16 matches float32, and a
tiny NOPE fits and tests on the GPU in bf16-mixed. Skipped where there is no GPU."""

import lightning.pytorch as pl
import pytest
import torch
from fake_data import tiny_unet_config, write_tiny_autoencoder

from nope_pl.data.datamodule import PairDataModule
from nope_pl.lit.nope import NopeModule

pytestmark = [pytest.mark.gpu,
              pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")]


def test_bf16_template_bank_on_cuda_matches_float32():
    from nope_pl.models.unet import PoseConditionedUNet
    from nope_pl.retrieval.bank import benchmark_templates, build_template_bank

    torch.manual_seed(0)
    unet = PoseConditionedUNet(tiny_unet_config()).cuda().eval()
    ref = torch.randn(2, 4, 8, 8, device="cuda")
    templates = benchmark_templates(torch.eye(3).expand(2, 3, 3), level=1)
    R = templates.R_templates.cuda()
    with torch.inference_mode():
        f32 = build_template_bank(unet, ref, R)
        bf16 = build_template_bank(unet, ref, R, dtype=torch.bfloat16)
    assert torch.allclose(f32.latents.float(), bf16.latents.float(), atol=5e-2, rtol=5e-2)


def test_tiny_fit_and_test_on_cuda_in_bf16(fake_dataset, tmp_path):
    model = NopeModule(unet=tiny_unet_config(), encoder=str(write_tiny_autoencoder(tmp_path / "ae")),
                       test_template_level=0, test_settings=["benchmark"], warmup_steps=1)
    dm = PairDataModule(root=str(fake_dataset), image_size=16, batch_size=8, serve_images=False)
    trainer = pl.Trainer(accelerator="gpu", devices=1, precision="bf16-mixed", max_steps=5,
                         logger=False, enable_progress_bar=False, enable_checkpointing=False,
                         limit_val_batches=0, default_root_dir=tmp_path)
    trainer.fit(model, dm)
    trainer.test(model, dm)
    assert trainer.global_step == 5
