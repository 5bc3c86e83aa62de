"""Appearance augmentation of training images (kornia), applied batched on the device."""

from __future__ import annotations

import kornia.augmentation as K
import torch
from torch import nn

__all__ = ["AppearanceAugmentation"]


class AppearanceAugmentation(nn.Module):
    """Colour jitter and blur that change appearance but never geometry (poses stay exact).

    Black background pixels stay black: augmentation is applied to the object only (the
    image is premultiplied by its alpha, so we re-mask with the non-black support).
    """

    def __init__(
        self,
        brightness: float = 0.2,
        contrast: float = 0.2,
        saturation: float = 0.2,
        hue: float = 0.02,
        p_jitter: float = 0.8,
        p_blur: float = 0.2,
    ) -> None:
        super().__init__()
        self.ops = K.AugmentationSequential(
            K.ColorJitter(brightness, contrast, saturation, hue, p=p_jitter),
            K.RandomGaussianBlur((3, 3), (0.1, 1.0), p=p_blur),
        )

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """images: (B, 3, H, W) in [0, 1] -> same shape."""
        support = (images.amax(dim=1, keepdim=True) > 0).float()
        return (self.ops(images) * support).clamp(0.0, 1.0)
