# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Scaling study"): the steps of `steps2x` grown with the
# data. `objects500+steps2x` gave each of its 6,500 training objects 4,800 x 64 pairs / 6,500;
# with the 2,000 composites the same share per object needs 4,800 x 8,500 / 6,500 = 6,300 steps
# (2.6x the quickstart's 2,400; the cosine schedule stretched to match). Composed after the
# data overlays; `nope_protocol`'s recipe since 2026-12-17 (session 14):
#   bash scripts/scaling/run_row.sh objects500+composites+steps2.6x
trainer:
  max_steps: 6300
  val_check_interval: 2100
