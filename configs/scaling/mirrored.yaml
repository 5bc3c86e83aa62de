# base: configs/quickstart.yaml + configs/scaling/objects500.yaml
# Scaling study row (docs/results.md, "Scaling study"): the 500-objects row plus the mirror
# image of every training object (`python -m nope_pl mirror`: each view flipped left-right, an
# exact view of the object reflected across its x-z plane, poses S R M). Still the 13 training
# categories only; twice the training objects (a bilaterally symmetric object's mirror is the
# same shape seen from mirrored cameras: 10 more views), no rendering. Row `objects500+mirrored`.
#   python -m nope_pl mirror data/scaling_objects500 data/scaling_objects500_mirror --splits train
#   bash scripts/scaling/run_row.sh objects500+mirrored
data:
  init_args:
    extra_train_roots: [data/scaling_objects500_mirror]
