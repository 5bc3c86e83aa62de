"""Fixtures of the retrieval tests; the fakes themselves are in retrieval_fakes.py."""

from __future__ import annotations

import math

import pytest
import torch
from retrieval_fakes import LATENT_SHAPE, FakeViewUNet  # noqa: F401


@pytest.fixture
def fake_unet():
    """Factory: ``fake_unet(symmetry_axis=None, order=1)`` -> FakeViewUNet in eval mode."""

    def make(symmetry_axis=None, order: int = 1, **kwargs) -> FakeViewUNet:
        return FakeViewUNet(symmetry_axis, order, **kwargs).eval()

    return make


@pytest.fixture
def ref_latents():
    """Factory: ``ref_latents(B)`` -> (B, c, h, w) phases, one object identity per reference."""

    def make(B: int, seed: int = 1) -> torch.Tensor:
        g = torch.Generator().manual_seed(seed)
        return torch.rand(B, *LATENT_SHAPE, generator=g) * (2 * math.pi)

    return make
