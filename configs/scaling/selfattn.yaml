# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Judging self-attention in the U-Net"): self-attention
# over the latent pixels in every transformer block of the CPU U-Net (the paper U-Net has it;
# the CPU one left it out for speed), so that at 16 x 16 every pixel can see the whole object
# where a front/back turn rearranges it. 1.30 M parameters instead of 1.19 M for about 1.5x the
# time per training step (scripts/scaling/unet_step_cost.py). Judged on held-out TRAINING
# categories, never on the unseen ones (bash scripts/scaling/cv_selfattn.sh).
model:
  init_args:
    unet:
      self_attention: true
