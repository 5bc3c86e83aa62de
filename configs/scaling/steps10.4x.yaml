# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Scaling study"): twice the steps of `steps5.2x`
# (25,200 instead of 12,600; the cosine schedule stretched to match), adopted by the
# held-out-category cross-validation of four times the steps (docs/results.md, "Judging four
# times the steps for the adopted recipe"). Composed after the data overlays; about 2.2 h on a
# 2-core CPU, resumable:
#   bash scripts/scaling/run_row.sh objects500+composites+steps10.4x
trainer:
  max_steps: 25200
  val_check_interval: 4200
