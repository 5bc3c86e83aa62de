# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Scaling study"): twice the steps of `steps10.4x`
# (50,400 instead of 25,200; the cosine schedule stretched to match): the next point of the
# steps curve with the composites, each doubling of which has so far raised the held-out
# categories, the novel instances and the unseen categories alike. Composed after the data
# overlays; about 4 h on an idle 2-core CPU (3.5 steps/s at its start, 2026-12-21),
# resumable (run it across sessions):
#   bash scripts/scaling/run_row.sh objects500+composites+steps20.8x
trainer:
  max_steps: 50400
  val_check_interval: 8400
