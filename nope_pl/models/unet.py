"""The pose-conditioned U-Net of NOPE: ``F(e_ref, R_query_ref) -> e_query``, in one file.

Data flow (shapes for the ``paper`` config; ``B`` items, e.g. B references x N templates):

    ref_latent (B, 4, 32, 32) --conv_in--> (B, 128, 32, 32)
    down:  level 0: 128 ch @ 32x32 -> level 1: 256 ch @ 16x16 -> level 2: 512 ch @ 8x8
    mid:   512 ch @ 8x8
    up:    mirror of down; each level concatenates the skip saved at the same level
    conv_out -> (B, 4, 32, 32) predicted query latent

    R_query_ref (B, 3, 3) --PoseEmbedding--> tokens (B, T, d), pooled (B, d)

Conditioning (``UNetConfig.conditioning``), at every resolution:
- ``cross_attention`` (the paper): after every ResBlock a transformer block whose
  cross-attention lets each latent pixel attend to the T pose tokens.
- ``film``: every ResBlock scales and shifts its features with the pooled pose vector.

Everything is batched: a template bank calls ``forward`` on B * N (reference, rotation) items in
chunks; nothing loops over items in Python.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

import torch
import torch.nn.functional as F
from torch import nn

from nope_pl.models.pose_embedding import PoseEmbedding

__all__ = ["UNetConfig", "PoseConditionedUNet"]


@dataclass
class UNetConfig:
    latent_channels: int = 4  # c: channels of the encoder latent, in and out
    latent_size: int = 32  # h = w of the training latents (FLOPs estimate, example inputs only)
    base_channels: int = 128  # width of level 0; level i has base_channels * channel_mults[i]
    channel_mults: tuple[int, ...] = (1, 2, 4)  # one entry per resolution, halving h, w each time
    num_res_blocks: int = 2  # ResBlocks per level, on the down path and on the up path
    conditioning: Literal["cross_attention", "film"] = "cross_attention"  # see module docstring
    self_attention: bool = True  # self-attention over latent pixels in every transformer block
    num_heads: int = 8  # attention heads; must divide every level's width
    pose_embed_dim: int = 512  # width d of the pose tokens / pooled pose vector
    pose_tokens: int = 4  # T: number of pose tokens cross-attention attends to
    pose_frequencies: int = 0  # Fourier features of the 6D input (0 = plain 6D, the paper)
    dropout: float = 0.0  # dropout inside ResBlocks and transformer MLPs
    norm_groups: int = 32  # GroupNorm groups (reduced to a divisor of the width where needed)
    residual: bool = False  # predict ref_latent + F(...) instead of the query latent directly


def _group_norm(channels: int, groups: int) -> nn.GroupNorm:
    return nn.GroupNorm(math.gcd(groups, channels), channels)


class ResBlock(nn.Module):
    """GroupNorm-SiLU-conv twice with a skip; optional FiLM from the pooled pose vector."""

    def __init__(
        self, in_ch: int, out_ch: int, film_dim: int | None, dropout: float, groups: int
    ) -> None:
        super().__init__()
        self.norm1 = _group_norm(in_ch, groups)
        self.conv1 = nn.Conv2d(in_ch, out_ch, 3, padding=1)
        self.film = nn.Linear(film_dim, 2 * out_ch) if film_dim else None
        self.norm2 = _group_norm(out_ch, groups)
        self.dropout = nn.Dropout(dropout)
        self.conv2 = nn.Conv2d(out_ch, out_ch, 3, padding=1)
        self.skip = nn.Conv2d(in_ch, out_ch, 1) if in_ch != out_ch else nn.Identity()

    def forward(self, x: torch.Tensor, pooled: torch.Tensor | None) -> torch.Tensor:
        h = self.conv1(F.silu(self.norm1(x)))
        h = self.norm2(h)
        if self.film is not None:
            scale, shift = self.film(F.silu(pooled))[:, :, None, None].chunk(2, dim=1)
            h = h * (1 + scale) + shift
        h = self.conv2(self.dropout(F.silu(h)))
        return self.skip(x) + h


class Attention(nn.Module):
    """Multi-head attention of ``x`` (B, L, C) over ``context`` (B, S, C_ctx), default itself."""

    def __init__(self, dim: int, context_dim: int, heads: int) -> None:
        super().__init__()
        if dim % heads:
            raise ValueError(f"num_heads={heads} does not divide the width {dim}")
        self.heads = heads
        self.to_q = nn.Linear(dim, dim, bias=False)
        self.to_kv = nn.Linear(context_dim, 2 * dim, bias=False)
        self.to_out = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor, context: torch.Tensor | None = None) -> torch.Tensor:
        context = x if context is None else context
        B, L, C = x.shape
        S = context.shape[1]
        q = self.to_q(x).view(B, L, self.heads, C // self.heads).transpose(1, 2)  # (B, H, L, C/H)
        k, v = self.to_kv(context).view(B, S, 2, self.heads, C // self.heads).permute(2, 0, 3, 1, 4)
        out = F.scaled_dot_product_attention(q, k, v)  # (B, H, L, C/H)
        return self.to_out(out.transpose(1, 2).reshape(B, L, C))


class TransformerBlock(nn.Module):
    """Over the h*w latent pixels: [self-attention], [cross-attention to pose tokens], MLP."""

    def __init__(
        self,
        ch: int,
        context_dim: int | None,
        self_attention: bool,
        heads: int,
        dropout: float,
        groups: int,
    ) -> None:
        super().__init__()
        self.norm = _group_norm(ch, groups)
        self.proj_in = nn.Linear(ch, ch)
        self.norm_self = nn.LayerNorm(ch) if self_attention else None
        self.attn_self = Attention(ch, ch, heads) if self_attention else None
        self.norm_cross = nn.LayerNorm(ch) if context_dim else None
        self.attn_cross = Attention(ch, context_dim, heads) if context_dim else None
        self.mlp = nn.Sequential(
            nn.LayerNorm(ch),
            nn.Linear(ch, 4 * ch),
            nn.GELU(),
            nn.Dropout(dropout),
            nn.Linear(4 * ch, ch),
        )
        self.proj_out = nn.Linear(ch, ch)

    def forward(self, x: torch.Tensor, tokens: torch.Tensor | None) -> torch.Tensor:
        B, C, H, W = x.shape
        h = self.proj_in(self.norm(x).flatten(2).transpose(1, 2))  # (B, H*W, C)
        if self.attn_self is not None:
            h = h + self.attn_self(self.norm_self(h))
        if self.attn_cross is not None:
            h = h + self.attn_cross(self.norm_cross(h), tokens)  # tokens: (B, T, d)
        h = h + self.mlp(h)
        h = self.proj_out(h).transpose(1, 2).reshape(B, C, H, W)  # (B, C, H, W)
        return x + h


class Stage(nn.Module):
    """One ResBlock followed, where configured, by one transformer block."""

    def __init__(self, in_ch: int, out_ch: int, config: UNetConfig) -> None:
        super().__init__()
        film = config.conditioning == "film"
        cross = config.conditioning == "cross_attention"
        self.res = ResBlock(
            in_ch,
            out_ch,
            config.pose_embed_dim if film else None,
            config.dropout,
            config.norm_groups,
        )
        self.attn = (
            TransformerBlock(
                out_ch,
                config.pose_embed_dim if cross else None,
                config.self_attention,
                config.num_heads,
                config.dropout,
                config.norm_groups,
            )
            if cross or config.self_attention
            else None
        )

    def forward(
        self, x: torch.Tensor, tokens: torch.Tensor | None, pooled: torch.Tensor | None
    ) -> torch.Tensor:
        x = self.res(x, pooled)
        return x if self.attn is None else self.attn(x, tokens)


class PoseConditionedUNet(nn.Module):
    """``F(ref_latent, R_query_ref) -> predicted query latent``; see the module docstring."""

    def __init__(self, config: UNetConfig) -> None:
        super().__init__()
        if config.conditioning not in ("cross_attention", "film"):
            raise ValueError(f"unknown conditioning {config.conditioning!r}")
        self.config = config
        widths = [config.base_channels * m for m in config.channel_mults]
        n_res = config.num_res_blocks

        cross = config.conditioning == "cross_attention"
        self.pose_embedding = PoseEmbedding(
            config.pose_embed_dim,
            num_tokens=config.pose_tokens if cross else 0,
            num_frequencies=config.pose_frequencies,
            pooled=not cross,
        )
        self.conv_in = nn.Conv2d(config.latent_channels, widths[0], 3, padding=1)

        self.down = nn.ModuleList()
        self.downsample = nn.ModuleList()
        ch = widths[0]
        for level, width in enumerate(widths):
            self.down.append(
                nn.ModuleList(Stage(ch if i == 0 else width, width, config) for i in range(n_res))
            )
            ch = width
            last = level == len(widths) - 1
            self.downsample.append(
                nn.Identity() if last else nn.Conv2d(ch, ch, 3, stride=2, padding=1)
            )

        self.mid = nn.ModuleList([Stage(ch, ch, config), Stage(ch, ch, config)])

        self.up = nn.ModuleList()
        self.upsample = nn.ModuleList()
        for level in reversed(range(len(widths))):
            width = widths[level]
            last = level == len(widths) - 1
            self.upsample.append(nn.Identity() if last else nn.Conv2d(ch, ch, 3, padding=1))
            # the first stage of a level takes the upsampled features concatenated with the skip
            self.up.append(
                nn.ModuleList(
                    Stage(ch + width if i == 0 else width, width, config) for i in range(n_res)
                )
            )
            ch = width

        self.norm_out = _group_norm(ch, config.norm_groups)
        self.conv_out = nn.Conv2d(ch, config.latent_channels, 3, padding=1)

    @property
    def downsample_factor(self) -> int:
        """Latent h, w must be multiples of this."""
        return 2 ** (len(self.config.channel_mults) - 1)

    def forward(self, ref_latent: torch.Tensor, R_query_ref: torch.Tensor) -> torch.Tensor:
        """Predict the query latent.

        Args:
            ref_latent: (B, c, h, w) reference latent (already scaled by the encoder).
            R_query_ref: (B, 3, 3) relative rotation reference camera -> query camera.

        Returns:
            (B, c, h, w) predicted query latent.
        """
        B, c, h, w = ref_latent.shape
        f = self.downsample_factor
        if c != self.config.latent_channels or h % f or w % f:
            raise ValueError(
                f"ref_latent {tuple(ref_latent.shape)}: need {self.config.latent_channels} channels"
                f" and h, w multiples of {f}"
            )
        if R_query_ref.shape != (B, 3, 3):
            raise ValueError(f"R_query_ref must be ({B}, 3, 3), got {tuple(R_query_ref.shape)}")

        # cross_attention: tokens (B, T, d), pooled None; film: tokens None, pooled (B, d)
        tokens, pooled = self.pose_embedding(R_query_ref.to(ref_latent.dtype))
        x = self.conv_in(ref_latent)  # (B, widths[0], h, w)
        skips = []
        for stages, downsample in zip(self.down, self.downsample, strict=True):
            for stage in stages:
                x = stage(x, tokens, pooled)
            skips.append(x)
            x = downsample(x)  # (B, width, h / 2^level, w / 2^level) after the last level
        for stage in self.mid:
            x = stage(x, tokens, pooled)
        for stages, upsample in zip(self.up, self.upsample, strict=True):
            if not isinstance(upsample, nn.Identity):
                x = F.interpolate(x, scale_factor=2.0, mode="nearest")  # (B, ch, 2h', 2w')
                x = upsample(x)
            x = torch.cat([x, skips.pop()], dim=1)  # (B, ch + width, h', w')
            for stage in stages:
                x = stage(x, tokens, pooled)
        out = self.conv_out(F.silu(self.norm_out(x)))  # (B, c, h, w)
        return ref_latent + out if self.config.residual else out

    def num_parameters(self, trainable_only: bool = False) -> int:
        return sum(p.numel() for p in self.parameters() if p.requires_grad or not trainable_only)

    def example_inputs(self, batch_size: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
        """Random latents and identity rotations at the configured latent size."""
        p = next(self.parameters())
        c, s = self.config.latent_channels, self.config.latent_size
        latent = torch.randn(batch_size, c, s, s, device=p.device, dtype=p.dtype)
        R = torch.eye(3, device=p.device, dtype=p.dtype).expand(batch_size, 3, 3)
        return latent, R

    @torch.no_grad()
    def flops_per_item(self) -> int:
        """Forward FLOPs for one (reference, rotation) item at ``latent_size`` (1 MAC = 2 FLOPs).

        Counted by ``torch.utils.flop_counter`` (convolutions, matmuls, attention); norms and
        activations are not counted. Attention runs on the math backend here because the counter
        does not see the fused CPU kernel.
        """
        from torch.nn.attention import SDPBackend, sdpa_kernel
        from torch.utils.flop_counter import FlopCounterMode

        counter = FlopCounterMode(display=False)
        with sdpa_kernel(SDPBackend.MATH), counter:
            self(*self.example_inputs(1))
        return int(counter.get_total_flops())

    def extra_repr(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in asdict(self.config).items())
