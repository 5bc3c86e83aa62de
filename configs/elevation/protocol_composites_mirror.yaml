# base: configs/elevation/protocol.yaml + configs/elevation/protocol_objects500.yaml
# The shipped protocol head's recipe (500 objects of the 13 training categories + 2,000
# composites) with the mirror image of every one of its objects (`python -m nope_pl mirror`):
# a flipped view is an exact view of the mirrored object at the same elevation, so the head
# sees twice the shapes and views at no rendering cost. Judged by the cross-validation over
# held-out training categories (scripts/elevation/category_cv.py), never on the unseen ones.
# The extra data, once (about 1 min on the 2-core CPU):
#   python -m nope_pl mirror data/scaling_objects500 data/scaling_objects500_mirror --splits train
#   python -m nope_pl mirror data/composite_train data/composite_train_mirror --splits train
trainer:
  default_root_dir: runs/elevation_composites_mirror
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_composites_mirror, name: protocol}
data:
  init_args:
    extra_train_roots: [data/composite_train, data/scaling_objects500_mirror, data/composite_train_mirror]
