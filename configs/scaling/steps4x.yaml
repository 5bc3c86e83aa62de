# base: configs/quickstart.yaml
# Scaling study factor (docs/results.md, "Scaling study"): 4x the quickstart's steps (9,600
# instead of 2,400; the cosine schedule stretched to match). Composed after a data overlay:
#   bash scripts/scaling/run_row.sh objects500+steps4x
trainer:
  max_steps: 9600
  val_check_interval: 1600
