# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Scaling study"): twice the steps of `steps20.8x`
# (100,800 instead of 50,400; the cosine schedule stretched to match): the point of the steps
# curve after it, run only if `steps20.8x` passes the rule fixed before its figures existed
# (docs/results.md: its novel instances at least +1.0 top-1 over `steps10.4x`, forward, the
# unseen categories not read). About 8 h on an idle 2-core CPU (3.5 steps/s), resumable (run it
# across sessions):
#   bash scripts/scaling/run_row.sh objects500+composites+steps41.6x
trainer:
  max_steps: 100800
  val_check_interval: 16800
