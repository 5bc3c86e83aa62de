"""A deterministic stand-in for the U-Net, with an object whose symmetry is known.

The fake object lives in the reference camera frame. The latent of a view is a fixed smooth
function (random Fourier features) of the viewing direction ``-R_query_ref[2, :]`` (centre ->
camera, reference camera frame), with phases taken from the reference latent (the object's
identity). A symmetric object averages the features over its symmetry rotations, so views
related by a symmetry have IDENTICAL latents; the fake U-Net and the fake "encoder" of a
query use the same function, so a query taken exactly at a template has distance 0 to it.
"""

from __future__ import annotations

import math

import torch

from nope_pl.geometry import rotation_about_axis

LATENT_SHAPE = (4, 8, 8)


class FakeViewUNet(torch.nn.Module):
    """``unet(ref_latent (M, c, h, w), R_query_ref (M, 3, 3)) -> (M, c, h, w)``.

    Args:
        symmetry_axis: (3,) object symmetry axis in the reference camera frame, or None.
        order: number of equivalent views about that axis (2: a 180-degree symmetry).
        frequency: scale of the Fourier features (radians of phase per radian of view change).
    """

    def __init__(self, symmetry_axis=None, order: int = 1, frequency: float = 4.0, seed: int = 0):
        super().__init__()
        g = torch.Generator().manual_seed(seed)
        D = math.prod(LATENT_SHAPE)
        self.register_buffer("W", torch.randn(D, 3, generator=g) * frequency)
        if symmetry_axis is None or order == 1:
            sym = torch.eye(3).unsqueeze(0)
        else:
            axis = torch.as_tensor(symmetry_axis, dtype=torch.float32).expand(order, 3)
            sym = rotation_about_axis(axis, torch.arange(order) * (2 * math.pi / order))
        self.register_buffer("symmetries", sym)  # (S, 3, 3)

    def forward(self, ref_latent: torch.Tensor, R_query_ref: torch.Tensor) -> torch.Tensor:
        M = ref_latent.shape[0]
        direction = -R_query_ref[:, 2, :]  # (M, 3) centre -> camera, reference frame
        views = direction @ self.symmetries.transpose(-1, -2)  # (S, M, 3) symmetric views
        phase = views @ self.W.T + ref_latent.reshape(M, -1)  # (S, M, D), autocast-eligible
        return torch.cos(phase).mean(0).reshape(M, *LATENT_SHAPE)
