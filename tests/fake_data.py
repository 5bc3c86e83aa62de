"""A tiny dataset in the on-disk layout, written without the renderer (fast unit tests)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import torch

from nope_pl.geometry import sample_upper_hemisphere_poses


def write_fake_split(
    root: Path, split: str, objects: list[tuple[str, str]], image_size: int = 16, seed: int = 0
) -> Path:
    """objects: (category synset, category name) per object. Images: a coloured disc whose
    position depends on the pose, so latents differ per view."""
    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    split_root = root / split
    meta = []
    for idx, (synset, name) in enumerate(objects):
        folder = split_root / "images" / f"{idx:06d}"
        folder.mkdir(parents=True, exist_ok=True)
        poses = sample_upper_hemisphere_poses(10, distance=2.0, generator=gen).numpy()
        K = np.array([[image_size, 0, image_size / 2], [0, image_size, image_size / 2], [0, 0, 1.0]])
        np.savez(folder / "poses.npz", ref=poses[:5], query=poses[5:], K=K)
        for v in range(10):
            img = np.zeros((image_size, image_size, 4), np.uint8)
            c = (int(image_size * (0.3 + 0.4 * (poses[v, 0, 0] + 1) / 2)), image_size // 2)
            color = tuple(int(x) for x in rng.integers(60, 255, 3))
            cv2.circle(img, c, image_size // 5, (*color, 255), -1)  # inside the frame
            kind = "ref" if v < 5 else "query"
            cv2.imwrite(str(folder / f"{v % 5:06d}_{kind}.png"), img)
        meta.append({"category": synset, "category_name": name, "obj_id": f"{name}_{idx}",
                     "diameter": 1.0, "symmetry": {"kind": "none", "axis": [0, 0, 1], "order": 1}})
    (split_root / "metaData_shapeNet.json").write_text(json.dumps(meta))
    return split_root


def write_fake_dataset(root: Path, image_size: int = 16) -> Path:
    write_fake_split(root, "train", [("02691156", "airplane"), ("03001627", "chair")] * 2, image_size, 0)
    write_fake_split(root, "novel_instances", [("02691156", "airplane"), ("03001627", "chair")], image_size, 1)
    write_fake_split(root, "unseen", [("02876657", "bottle"), ("03797390", "mug")], image_size, 2)
    return root


class FakeEncoder:
    """Average-pools by 4 and keeps 4 channels; ``fingerprint`` is settable."""

    def __init__(self, fingerprint: str = "fake-v1") -> None:
        self.fingerprint = fingerprint
        self.calls = 0

    def encode(self, images: torch.Tensor) -> torch.Tensor:
        self.calls += 1
        pooled = torch.nn.functional.avg_pool2d(images, 4)
        return torch.cat([pooled, pooled.mean(1, keepdim=True)], dim=1)


def write_tiny_autoencoder(path: Path, seed: int | None = None) -> Path:
    """A randomly initialised 2-level diffusers AutoencoderKL (downsample 2), saved to ``path``
    (its own ``seed`` when given, without touching the global RNG)."""
    from diffusers import AutoencoderKL

    if seed is not None:
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            return write_tiny_autoencoder(path)
    AutoencoderKL(
        block_out_channels=(8, 16),
        down_block_types=("DownEncoderBlock2D",) * 2,
        up_block_types=("UpDecoderBlock2D",) * 2,
        latent_channels=4,
        layers_per_block=1,
        norm_num_groups=4,
        sample_size=16,
    ).save_pretrained(path)
    return path


def tiny_unet_config():
    from nope_pl.models.unet import UNetConfig

    return UNetConfig(latent_size=8, base_channels=16, channel_mults=(1, 2), num_res_blocks=1,
                      num_heads=2, pose_embed_dim=32, pose_tokens=2, norm_groups=4,
                      self_attention=False)
