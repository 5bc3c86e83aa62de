# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
#       + configs/scaling/framed.yaml
# Scaling study factor (docs/results.md, "Judging framed composites in the U-Net's data"): the
# steps of `steps2.6x` grown with the data again. With the 2,000 framed composites beside the
# 2,000 stacked ones the same share of pairs per object as `objects500+composites+steps2.6x`
# needs 6,300 x 10,500 / 8,500 = 7,800 steps (3.25x the quickstart's 2,400; the cosine schedule
# stretched to match). Composed after the data overlays; fixed before the framed verdict as
# `nope_protocol`'s recipe if the framed composites are adopted:
#   bash scripts/scaling/run_row.sh objects500+composites+framed+steps3.25x
trainer:
  max_steps: 7800
  val_check_interval: 2600
