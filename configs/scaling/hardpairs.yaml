# base: configs/quickstart.yaml + configs/scaling/objects500.yaml
# Scaling study row (docs/results.md, "Scaling study"): harder pairs over-sampled. Every
# training pair whose relative rotation is 120 degrees or more (36 % of the pairs of random
# upper-hemisphere views) appears twice per epoch, so that they make about half of what the
# U-Net sees: the large rotations are where the back of the object must be imagined, and
# front/back flips are the largest error class. Row `objects500+hardpairs`.
#   bash scripts/scaling/run_row.sh objects500+hardpairs
data:
  init_args:
    hard_pair_min_deg: 120
    hard_pair_repeat: 2
