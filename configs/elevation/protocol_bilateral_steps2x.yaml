# base: configs/elevation/protocol.yaml + configs/elevation/protocol_objects500.yaml
#       + configs/elevation/protocol_composites.yaml + configs/elevation/protocol_composites_steps2x.yaml
# The shipped protocol head's recipe (500 objects x 13 training categories + 2,000 stacked
# composites, 3,000 steps, read with the view-and-mirror average) plus 2,000 composites of the
# third grammar, `bilateral`: random shapes mirror-symmetric across a vertical plane, their two
# ends unlike (no benchmark category). Judged by scripts/elevation/category_cv.py (held-out
# TRAINING categories), never on the unseen ones.
# The extra data, once (about 2 min on an idle 2-core CPU):
#   python -m nope_pl render --source bilateral --out data/bilateral_train --train 2000 \
#       --splits train --train-categories all --image-size 64
trainer:
  default_root_dir: runs/elevation_bilateral_steps2x
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_bilateral_steps2x, name: protocol}
data:
  init_args:
    extra_train_roots: [data/composite_train, data/bilateral_train]
