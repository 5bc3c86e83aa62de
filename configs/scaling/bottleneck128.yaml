# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Judging a wider U-Net bottleneck"): U-Net capacity
# where it is cheapest. The CPU U-Net's levels 32 @ 16x16, 64 @ 8x8, 64 @ 4x4 become
# 32 / 64 / 128 (channel_mults [1, 2, 4], the paper U-Net's multipliers at the CPU width):
# 2.96 M parameters instead of 1.19 M for 1.05-1.3x the time per training step
# (scripts/scaling/unet_step_cost.py), the added
# width where every latent pixel sees the whole object (4 x 4). Judged on held-out TRAINING
# categories, never on the unseen ones (bash scripts/scaling/cv_bottleneck.sh).
model:
  init_args:
    unet:
      channel_mults: [1, 2, 4]
