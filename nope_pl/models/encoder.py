"""Frozen image encoder: a diffusers ``AutoencoderKL`` turning images into NOPE latents.

One loading path serves both encoders the project knows:
- ``pretrained="embedded"`` (default): the small KL autoencoder shipped inside the package
  (``nope_pl/assets/encoder/nope_small_kl``, trained by ``configs/encoder/nope_small_kl.yaml``),
  so an offline install works. 64 px images -> 4 x 16 x 16 latents (downsample factor 4).
- the paper's Stable Diffusion VAE, from a local directory (e.g. an SD 1.5 checkout with
  ``subfolder="vae"``) or a hub id such as ``stabilityai/sd-vae-ft-mse`` (needs a network or the
  Hugging Face cache). 256 px images -> 4 x 32 x 32 latents (factor 8).

Latent = ``(latent_dist.mode() - shift_factor) * scaling_factor``, both read from the VAE's config
(``shift_factor`` is absent, i.e. 0, for SD 1.x / 2.x VAEs). The encoder is always in eval mode and
never receives gradients.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import threading
import warnings
from importlib import resources
from pathlib import Path
from urllib.parse import urlparse

import torch
from diffusers import AutoencoderKL
from torch import nn

__all__ = ["FrozenEncoder", "EMBEDDED_ENCODER_NAME", "embedded_encoder_dir", "update_with_weights"]

#: Asset directory name of the shipped encoder under ``nope_pl/assets/encoder/``.
EMBEDDED_ENCODER_NAME = "nope_small_kl"

_DTYPES = {"float32": torch.float32, "float16": torch.float16, "bfloat16": torch.bfloat16}
_HUB_TIMEOUT_S = 3.0


def embedded_encoder_dir() -> Path:
    """Directory of the shipped encoder (``config.json`` + ``diffusion_pytorch_model.safetensors``)."""
    return Path(str(resources.files("nope_pl") / "assets" / "encoder" / EMBEDDED_ENCODER_NAME))


def _hub_reachable(timeout_s: float = _HUB_TIMEOUT_S) -> bool:
    """Whether the Hugging Face endpoint accepts a TCP connection within ``timeout_s``.

    Name resolution runs in a daemon thread, since ``getaddrinfo`` ignores socket timeouts.
    """
    if os.environ.get("HF_HUB_OFFLINE", "0").lower() in ("1", "true", "yes"):
        return False
    host = urlparse(os.environ.get("HF_ENDPOINT", "https://huggingface.co")).hostname
    result: list[bool] = []

    def probe() -> None:
        try:
            socket.create_connection((host, 443), timeout=timeout_s).close()
            result.append(True)
        except OSError:
            result.append(False)

    thread = threading.Thread(target=probe, daemon=True)
    thread.start()
    thread.join(2 * timeout_s)
    return bool(result and result[0])


def _load_autoencoder(pretrained: str, subfolder: str | None, dtype: torch.dtype) -> AutoencoderKL:
    # low_cpu_mem_usage=False: the default needs `accelerate` and warns without it
    kwargs = {"subfolder": subfolder, "torch_dtype": dtype, "low_cpu_mem_usage": False}
    if pretrained == "embedded":
        path = embedded_encoder_dir()
        if not (path / "config.json").is_file():
            raise FileNotFoundError(
                f"FrozenEncoder(pretrained='embedded'): the shipped encoder is missing at {path}; "
                "train it with `python -m nope_pl fit --config configs/encoder/nope_small_kl.yaml`"
            )
        return AutoencoderKL.from_pretrained(path, torch_dtype=dtype, low_cpu_mem_usage=False)
    path = Path(pretrained).expanduser()
    if path.is_dir():
        return AutoencoderKL.from_pretrained(path, **kwargs)
    if pretrained.startswith((".", "/", "~")) or pretrained.count("/") > 1:
        raise FileNotFoundError(f"FrozenEncoder(pretrained={pretrained!r}): no such directory")
    # A hub id: the local Hugging Face cache first, then the network if it answers quickly.
    try:
        with warnings.catch_warnings():  # diffusers passes a deprecated argument to the hub
            warnings.filterwarnings("ignore", message=".*local_dir_use_symlinks.*")
            return AutoencoderKL.from_pretrained(pretrained, local_files_only=True, **kwargs)
    except (OSError, ValueError):
        pass
    if not _hub_reachable():
        raise FileNotFoundError(
            f"FrozenEncoder(pretrained={pretrained!r}): neither a local directory nor a cached "
            "hub model, and the Hugging Face hub is unreachable. Pass a directory holding the "
            "VAE (config.json + weights), or pretrained='embedded' for the shipped encoder."
        )
    return AutoencoderKL.from_pretrained(pretrained, **kwargs)


def update_with_weights(h, state_dict: dict[str, torch.Tensor]) -> None:
    """Feed a state dict to the hash ``h`` (``hashlib``): every tensor's name, dtype and bytes, in
    the dict's order. The encoder's :attr:`~FrozenEncoder.fingerprint` and the sweeps' progress
    files (:mod:`nope_pl.sweeps.perturb`) name weights this way."""
    for name, tensor in state_dict.items():
        h.update(name.encode())
        h.update(str(tensor.dtype).encode())
        h.update(tensor.detach().cpu().contiguous().reshape(-1).view(torch.uint8).numpy().tobytes())


class FrozenEncoder(nn.Module):
    """A frozen ``AutoencoderKL``: images in [0, 1] <-> scaled latents.

    Args:
        pretrained: ``"embedded"`` (the shipped encoder), a local directory holding a diffusers
            ``AutoencoderKL`` (``config.json`` + weights), or a Hugging Face hub id.
        subfolder: sub-directory of ``pretrained`` holding the VAE (``"vae"`` for a full Stable
            Diffusion pipeline checkout).
        dtype: weight and compute dtype: ``float32``, ``float16`` or ``bfloat16``. Latents are
            returned as float32 whatever the compute dtype.
    """

    def __init__(
        self, pretrained: str = "embedded", subfolder: str | None = None, dtype: str = "float32"
    ) -> None:
        super().__init__()
        if dtype not in _DTYPES:
            raise ValueError(f"FrozenEncoder(dtype={dtype!r}): choose one of {sorted(_DTYPES)}")
        self.pretrained = pretrained
        self.vae = _load_autoencoder(pretrained, subfolder, _DTYPES[dtype])
        self.vae.requires_grad_(False)
        self.vae.eval()
        super().train(False)

    def train(self, mode: bool = True) -> FrozenEncoder:
        """Stays in eval mode whatever ``mode`` says (the encoder is never trained)."""
        return super().train(False)

    # --- constants of the VAE, all read from its config --------------------------------------

    @property
    def scaling_factor(self) -> float:
        return float(self.vae.config.scaling_factor)

    @property
    def shift_factor(self) -> float:
        return float(self.vae.config.get("shift_factor", None) or 0.0)

    @property
    def latent_channels(self) -> int:
        return int(self.vae.config.latent_channels)

    @property
    def downsample_factor(self) -> int:
        """Image size / latent size: one halving per encoder block but the last."""
        return 2 ** (len(self.vae.config.block_out_channels) - 1)

    def latent_shape(self, image_size: int | tuple[int, int]) -> tuple[int, int, int]:
        """``(c, h, w)`` of the latent of an ``image_size`` (H or (H, W)) image."""
        H, W = (image_size, image_size) if isinstance(image_size, int) else image_size
        f = self.downsample_factor
        if H % f or W % f:
            raise ValueError(f"image size {(H, W)} is not a multiple of {f}")
        return self.latent_channels, H // f, W // f

    @property
    def fingerprint(self) -> str:
        """Stable hex digest of the VAE config and weights, for invalidating latent caches.

        Private config keys (``_name_or_path``, ``_diffusers_version``) are ignored, so the same
        weights loaded from another directory give the same fingerprint. Hashes every weight
        (about a second for the SD VAE): compute it once per cache.
        """
        h = hashlib.sha256()
        config = {k: v for k, v in dict(self.vae.config).items() if not k.startswith("_")}
        h.update(json.dumps(config, sort_keys=True, default=str).encode())
        update_with_weights(h, self.vae.state_dict())
        return h.hexdigest()[:16]

    # --- encode / decode -----------------------------------------------------------------------

    @torch.no_grad()
    def encode(self, images: torch.Tensor) -> torch.Tensor:
        """Images -> scaled latents.

        Args:
            images: (B, 3, H, W) RGB float in [0, 1], H and W multiples of ``downsample_factor``.

        Returns:
            (B, c, H / f, W / f) float32 ``(latent_dist.mode() - shift) * scaling_factor``.
        """
        if images.dim() != 4 or images.shape[1] != 3:
            raise ValueError(f"expected images (B, 3, H, W), got {tuple(images.shape)}")
        x = images.to(self.vae.dtype) * 2.0 - 1.0  # the VAE works on [-1, 1]
        mode = self.vae.encode(x).latent_dist.mode()
        return ((mode.float() - self.shift_factor) * self.scaling_factor).contiguous()

    @torch.no_grad()
    def decode(self, latents: torch.Tensor) -> torch.Tensor:
        """Scaled latents (B, c, h, w) -> images (B, 3, h * f, w * f) float32 in [0, 1]."""
        z = latents.to(self.vae.dtype) / self.scaling_factor + self.shift_factor
        x = self.vae.decode(z).sample.float()
        return ((x + 1.0) / 2.0).clamp(0.0, 1.0)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Same as :meth:`encode`."""
        return self.encode(images)

    def extra_repr(self) -> str:
        return (
            f"pretrained={self.pretrained!r}, latent_channels={self.latent_channels}, "
            f"downsample_factor={self.downsample_factor}, scaling_factor={self.scaling_factor:.5g}"
        )
