"""Relative-rotation embedding: the pose condition of the NOPE U-Net.

``R_query_ref (B, 3, 3)`` -> 6D (first two ROWS, :func:`nope_pl.geometry.matrix_to_rotation_6d`)
-> optional Fourier features -> MLP -> ``tokens (B, T, d)`` for cross-attention and/or a
``pooled (B, d)`` vector for FiLM (only the heads a model uses are built, so every parameter
receives gradients).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from nope_pl.geometry import matrix_to_rotation_6d

__all__ = ["PoseEmbedding"]


class PoseEmbedding(nn.Module):
    """MLP embedding of a relative rotation.

    Args:
        embed_dim: width ``d`` of every token and of the pooled vector.
        num_tokens: number of tokens ``T`` the cross-attention attends to (0: no token head).
            With one token a cross-attention layer can only add the same vector at every pixel;
            several tokens let each pixel pick its own mixture.
        pooled: build the pooled-vector head (FiLM).
        num_frequencies: Fourier features ``sin/cos(2^k pi x)``, k < F, appended to the raw 6D
            input (0 = the plain 6D vector, as in the paper). More frequencies make the
            embedding more sensitive to small rotation differences.
        hidden_dim: MLP width, default ``embed_dim``.
    """

    def __init__(
        self,
        embed_dim: int = 256,
        num_tokens: int = 4,
        num_frequencies: int = 0,
        pooled: bool = True,
        hidden_dim: int | None = None,
    ) -> None:
        super().__init__()
        hidden_dim = hidden_dim or embed_dim
        self.embed_dim = embed_dim
        self.num_tokens = num_tokens
        self.num_frequencies = num_frequencies
        in_dim = 6 * (1 + 2 * num_frequencies)
        self.mlp = nn.Sequential(
            nn.Linear(in_dim, hidden_dim),
            nn.SiLU(),
            nn.Linear(hidden_dim, hidden_dim),
            nn.SiLU(),
        )
        self.to_tokens = nn.Linear(hidden_dim, num_tokens * embed_dim) if num_tokens else None
        self.token_norm = nn.LayerNorm(embed_dim) if num_tokens else None
        self.to_pooled = nn.Linear(hidden_dim, embed_dim) if pooled else None
        frequencies = (2.0 ** torch.arange(num_frequencies)) * math.pi
        self.register_buffer("frequencies", frequencies, persistent=False)

    def features(self, R: torch.Tensor) -> torch.Tensor:
        """(B, 3, 3) rotation -> (B, 6 * (1 + 2F)) MLP input."""
        x = matrix_to_rotation_6d(R)  # (B, 6)
        if self.num_frequencies == 0:
            return x
        angles = x.unsqueeze(-1) * self.frequencies.to(x.dtype)  # (B, 6, F)
        return torch.cat([x, angles.sin().flatten(1), angles.cos().flatten(1)], dim=-1)

    def forward(self, R: torch.Tensor) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        """Embed rotations.

        Args:
            R: (B, 3, 3) relative rotation ``R_query_ref``.

        Returns:
            tokens: (B, T, d) context for cross-attention, None without a token head.
            pooled: (B, d) vector for FiLM, None without a pooled head.
        """
        if R.shape[-2:] != (3, 3) or R.dim() != 3:
            raise ValueError(f"expected R of shape (B, 3, 3), got {tuple(R.shape)}")
        h = self.mlp(self.features(R))  # (B, hidden)
        tokens = pooled = None
        if self.to_tokens is not None:
            tokens = self.to_tokens(h).view(-1, self.num_tokens, self.embed_dim)  # (B, T, d)
            tokens = self.token_norm(tokens)
        if self.to_pooled is not None:
            pooled = self.to_pooled(h)  # (B, d)
        return tokens, pooled
