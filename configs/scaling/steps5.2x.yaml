# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Scaling study"): twice the steps of `steps2.6x`
# (12,600 instead of 6,300; the cosine schedule stretched to match), adopted by the
# held-out-category cross-validation of 2x the steps (docs/results.md, "Judging twice the steps
# for the adopted recipe"). Composed after the data overlays:
#   bash scripts/scaling/run_row.sh objects500+composites+steps5.2x
trainer:
  max_steps: 12600
  val_check_interval: 4200
