# base: configs/quickstart.yaml
# Scaling study factor (docs/results.md, "Scaling study"): 2x the quickstart's steps (4,800
# instead of 2,400; the cosine schedule stretched to match). Composed after a data overlay:
#   bash scripts/scaling/run_row.sh objects500+steps2x
trainer:
  max_steps: 4800
  val_check_interval: 1600
