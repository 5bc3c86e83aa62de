# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Judging FiLM against cross-attention"): the issue's
# "cross-attention vs FiLM". Every ResBlock scales and shifts its features with one pooled pose
# vector instead of the transformer blocks' cross-attention to the pose tokens: 0.85 M
# parameters instead of 1.19 M, about 0.6x the time per training step
# (scripts/scaling/unet_step_cost.py). Judged on held-out TRAINING categories, never on the
# unseen ones (bash scripts/scaling/cv_film.sh).
model:
  init_args:
    unet:
      conditioning: film
