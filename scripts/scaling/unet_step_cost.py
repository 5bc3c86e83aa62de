"""Training-step cost of U-Net capacity variants, side by side in one run (docs/results.md,
"Judging a wider U-Net bottleneck"): one forward, backward and AdamW step of a batch of 64 at
the quickstart's latent size (4 x 16 x 16), median of 6 steps after 2 warm-up steps.

    .venv/bin/python scripts/scaling/unet_step_cost.py
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import torch
import yaml

from nope_pl.models.unet import PoseConditionedUNet, UNetConfig

REPO = Path(__file__).resolve().parents[2]
#: variant -> fields changed against configs/model/unet_cpu.yaml
VARIANTS = {
    "baseline": {},
    "self-attention": {"self_attention": True},
    "base width 48": {"base_channels": 48},
    "2 ResBlocks per level": {"num_res_blocks": 2},
    "bottleneck 128 (channel_mults [1, 2, 4])": {"channel_mults": [1, 2, 4]},
    "FiLM instead of cross-attention": {"conditioning": "film"},
}


def step_ms(config: UNetConfig, batch: int = 64, steps: int = 8) -> float:
    torch.manual_seed(0)
    net = PoseConditionedUNet(config)
    opt = torch.optim.AdamW(net.parameters(), 1e-3)
    x = torch.randn(batch, config.latent_channels, config.latent_size, config.latent_size)
    R = torch.linalg.qr(torch.randn(batch, 3, 3))[0]
    times = []
    for _ in range(steps):
        t = time.perf_counter()
        loss = (net(x, R) - x).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t)
    return 1000 * statistics.median(times[2:])


def main() -> None:
    base = yaml.safe_load((REPO / "configs/model/unet_cpu.yaml").read_text())
    rows = []
    for name, change in VARIANTS.items():
        config = UNetConfig(**{**base, **change})
        params = sum(p.numel() for p in PoseConditionedUNet(config).parameters())
        rows.append((name, params / 1e6, step_ms(config)))
    ref = rows[0][2]
    print("| variant | parameters (M) | ms per step | x baseline |\n|---|---|---|---|")
    for name, params, ms in rows:
        print(f"| {name} | {params:.2f} | {ms:.0f} | {ms / ref:.2f} |")


if __name__ == "__main__":
    main()
