# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Scaling study"): twice the steps of `steps10.4x`
# (50,400 instead of 25,200; the cosine schedule stretched to match): the next point of the
# steps curve with the composites, each doubling of which has so far raised the held-out
# categories, the novel instances and the unseen categories alike. Composed after the data
# overlays; about 5.6 h on a 2-core CPU, resumable (run it across sessions):
#   bash scripts/scaling/run_row.sh objects500+composites+steps20.8x
trainer:
  max_steps: 50400
  val_check_interval: 8400
