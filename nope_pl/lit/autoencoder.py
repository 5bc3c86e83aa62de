"""Training the embedded encoder: a small diffusers ``AutoencoderKL`` on the synthetic renders.

Loss per image (means over pixels and channels, images in [-1, 1] as the VAE sees them)::

    l1_weight * |x - x_hat| + l2_weight * (x - x_hat)^2 + edge_weight * |grad x - grad x_hat|
    + kl_weight * KL(q(z|x) || N(0, I)) / (3 H W)

The KL is summed over latent elements and divided by the number of image values, which gives
``kl_weight`` the meaning it has in the Stable Diffusion VAE recipe (there 1e-6 against a summed
L1). No GAN and no perceptual loss: the latent only has to be a faithful, smooth code for L2
template matching. Validation logs L1 and PSNR per validation split, reconstructing from
``latent_dist.mode()`` exactly as :class:`~nope_pl.models.encoder.FrozenEncoder` encodes.

:class:`ExportAutoencoder` (a callback: all file I/O) computes the latent scaling factor the SD
way, ``1 / std`` of the training latents, and writes the VAE with ``save_pretrained``.
"""

from __future__ import annotations

import copy
import json
import math
import time
from pathlib import Path

import lightning.pytorch as pl
import torch
from diffusers import AutoencoderKL
from kornia.filters import spatial_gradient

from nope_pl.atomic import atomic_directory
from nope_pl.lit.callbacks import run_dir
from nope_pl.lit.resume import ResumableRngState
from nope_pl.lit.schedule import total_training_steps, warmup_cosine_scheduler

__all__ = ["AutoencoderModule", "ExportAutoencoder", "psnr"]


def psnr(images: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """(B,) peak signal-to-noise ratio in dB of images (B, 3, H, W) in [0, 1]."""
    mse = (images - target).square().flatten(1).mean(1)
    return -10.0 * torch.log10(mse.clamp_min(1e-10))


class AutoencoderModule(ResumableRngState, pl.LightningModule):
    """Trains a diffusers ``AutoencoderKL`` (the architecture fields are its config fields).

    Args:
        block_out_channels: encoder/decoder widths; downsample factor is 2^(len - 1).
        layers_per_block: ResNet blocks per encoder level (the decoder has one more).
        latent_channels: channels c of the latent.
        norm_num_groups: GroupNorm groups (must divide every width).
        mid_block_add_attention: self-attention in the bottleneck of encoder and decoder.
        l1_weight / l2_weight / edge_weight / kl_weight: loss weights, see the module docstring.
        sample_posterior: train on ``latent_dist.sample()`` (a VAE) rather than the mode.
        lr / weight_decay / warmup_steps / min_lr_ratio: AdamW, linear warm-up, then cosine
            decay to ``min_lr_ratio * lr`` over the run's steps.
    """

    def __init__(
        self,
        block_out_channels: tuple[int, ...] = (32, 64, 64),
        layers_per_block: int = 1,
        latent_channels: int = 4,
        norm_num_groups: int = 32,
        mid_block_add_attention: bool = True,
        l1_weight: float = 1.0,
        l2_weight: float = 0.0,
        edge_weight: float = 0.0,
        kl_weight: float = 1e-6,
        sample_posterior: bool = True,
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        warmup_steps: int = 100,
        min_lr_ratio: float = 0.05,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        levels = len(block_out_channels)
        self.vae = AutoencoderKL(
            in_channels=3,
            out_channels=3,
            down_block_types=("DownEncoderBlock2D",) * levels,
            up_block_types=("UpDecoderBlock2D",) * levels,
            block_out_channels=tuple(block_out_channels),
            layers_per_block=layers_per_block,
            latent_channels=latent_channels,
            norm_num_groups=norm_num_groups,
            mid_block_add_attention=mid_block_add_attention,
            scaling_factor=1.0,  # set from the data by ExportAutoencoder
        )
        self.weights = {"l1": l1_weight, "l2": l2_weight, "edge": edge_weight, "kl": kl_weight}
        self.sample_posterior = sample_posterior
        self.lr, self.weight_decay = lr, weight_decay
        self.warmup_steps, self.min_lr_ratio = warmup_steps, min_lr_ratio

    def forward(
        self, images: torch.Tensor, sample: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Images (B, 3, H, W) in [0, 1] -> (reconstruction in [-1, 1] unclamped, KL (B,))."""
        x = images * 2.0 - 1.0
        posterior = self.vae.encode(x).latent_dist
        z = posterior.sample() if sample else posterior.mode()  # (B, c, H / f, W / f)
        return self.vae.decode(z).sample, posterior.kl()

    def losses(self, images: torch.Tensor, sample: bool) -> dict[str, torch.Tensor]:
        x = images * 2.0 - 1.0
        x_hat, kl = self(images, sample=sample)
        terms = {
            "l1": (x_hat - x).abs().mean(),
            "l2": (x_hat - x).square().mean(),
            "kl": kl.mean() / x[0].numel(),
        }
        if self.weights["edge"] > 0:
            terms["edge"] = (spatial_gradient(x_hat) - spatial_gradient(x)).abs().mean()
        terms["loss"] = sum(self.weights[k] * v for k, v in terms.items())
        terms["psnr"] = psnr(((x_hat + 1) / 2).clamp(0, 1), images).mean()
        return terms

    def training_step(self, images: torch.Tensor, batch_idx: int) -> torch.Tensor:
        terms = self.losses(images, sample=self.sample_posterior)
        loss = terms.pop("loss")
        self.log("train/loss", loss, prog_bar=True)
        self.log_dict({f"train/{k}": v for k, v in terms.items()})
        return loss

    def validation_step(
        self, images: torch.Tensor, batch_idx: int, dataloader_idx: int = 0
    ) -> None:
        terms = self.losses(images, sample=False)
        names = getattr(self.trainer.datamodule, "val_names", None) if self._trainer else None
        name = names[dataloader_idx] if names else str(dataloader_idx)
        self.log_dict(
            {f"val_{name}/{k}": terms[k] for k in ("l1", "psnr")},
            batch_size=images.shape[0],
            add_dataloader_idx=False,
            prog_bar=True,
        )

    def configure_optimizers(self):
        optimizer = torch.optim.AdamW(
            self.vae.parameters(), lr=self.lr, weight_decay=self.weight_decay
        )
        total = max(total_training_steps(self) or 1, 1)
        schedule = warmup_cosine_scheduler(
            optimizer, min(self.warmup_steps, total), total, min_ratio=self.min_lr_ratio
        )
        return {"optimizer": optimizer, "lr_scheduler": schedule}

    @torch.no_grad()
    def latent_std(self, dataloader, max_batches: int = 50) -> float:
        """Standard deviation of ``latent_dist.mode()`` over (up to) ``max_batches`` batches."""
        was_training = self.vae.training
        self.vae.eval()
        total, total_sq, count = 0.0, 0.0, 0
        for i, images in enumerate(dataloader):
            if i >= max_batches:
                break
            z = self.vae.encode(images.to(self.device) * 2.0 - 1.0).latent_dist.mode().double()
            total, total_sq, count = (
                total + z.sum().item(),
                total_sq + z.square().sum().item(),
                count + z.numel(),
            )
        self.vae.train(was_training)
        mean = total / count
        return math.sqrt(max(total_sq / count - mean**2, 1e-12))


class ExportAutoencoder(pl.Callback):
    """At the end of ``fit``: set ``scaling_factor = 1 / std(latents)`` and ``save_pretrained``.

    Writes ``config.json`` + ``diffusion_pytorch_model.safetensors`` (loadable by
    :class:`~nope_pl.models.encoder.FrozenEncoder`) and ``export_info.json`` (last validation
    metrics, steps, training time) into ``dirpath`` (default ``<run dir>/export``). Skipped in
    ``fast_dev_run``. Copy the folder to ``nope_pl/assets/encoder/nope_small_kl`` to ship it.

    Args:
        dirpath: output directory (None: ``<run dir>/export``).
        scaling_batches: training batches the latent std is computed over.
        dtype: stored weight dtype (``float16`` halves the file; loading casts to float32).
    """

    def __init__(
        self, dirpath: str | None = None, scaling_batches: int = 50, dtype: str = "float16"
    ) -> None:
        self.dirpath = dirpath
        self.scaling_batches = scaling_batches
        self.dtype = {"float32": torch.float32, "float16": torch.float16}[dtype]
        self._start = time.time()

    def on_fit_start(self, trainer: pl.Trainer, pl_module: pl.LightningModule) -> None:
        self._start = time.time()

    def on_fit_end(self, trainer: pl.Trainer, pl_module: AutoencoderModule) -> None:
        if trainer.fast_dev_run:
            return
        # every rank: trainer.log_dir is a collective under DDP; only rank 0 writes
        out = Path(self.dirpath) if self.dirpath else run_dir(trainer) / "export"
        if not trainer.is_global_zero:
            return
        std = pl_module.latent_std(trainer.datamodule.train_dataloader(), self.scaling_batches)
        vae = pl_module.vae
        vae.register_to_config(scaling_factor=1.0 / std)
        # a cast copy: ModelMixin.to(dtype) warns, and the trained module stays as it is
        stored = copy.deepcopy(vae).half() if self.dtype == torch.float16 else vae
        info = {
            "scaling_factor": 1.0 / std,
            "latent_std": std,
            "global_step": trainer.global_step,
            "train_minutes": round((time.time() - self._start) / 60, 2),
            "val_metrics": {
                k: round(float(v), 4)
                for k, v in trainer.callback_metrics.items()
                if k.startswith("val")
            },
            "hparams": dict(pl_module.hparams),
        }
        with atomic_directory(out) as tmp:  # a kill leaves the old export or the new one
            stored.save_pretrained(tmp, safe_serialization=True)
            (tmp / "export_info.json").write_text(json.dumps(info, indent=2, default=list) + "\n")
