# base: configs/elevation/protocol.yaml + configs/elevation/protocol_objects500.yaml
# The protocol head with a generic shape family: the 500-objects render of the 13 training
# categories plus 2,000 random upright composites of primitives (`render --source composite`:
# boxes, cylinders, cones, ellipsoids and lathe profiles stacked on a base, random textures;
# no benchmark category), so that the head learns elevation cues of standing objects in
# general rather than of 13 categories. Judged by the cross-validation over held-out TRAINING
# categories (scripts/elevation/category_cv.py), never on the unseen ones.
# The extra data, once (about 2 min on an idle 2-core CPU; 2,000 more rendered at 19 objects/s):
#   python -m nope_pl render --source composite --out data/composite_train --train 2000 \
#       --splits train --train-categories all --image-size 64
#   python -m nope_pl fit --config configs/elevation/protocol.yaml \
#       --config configs/elevation/protocol_objects500.yaml --config configs/elevation/protocol_composites.yaml
trainer:
  default_root_dir: runs/elevation_composites
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_composites, name: protocol}
data:
  init_args:
    extra_train_roots: [data/composite_train]
