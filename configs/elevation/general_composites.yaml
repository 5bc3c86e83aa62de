# base: configs/elevation/protocol.yaml + configs/elevation/general.yaml
# The general head (all 23 categories, paired with nope_general) plus the 2,000 random upright
# composites of primitives that made the protocol head better on categories it never saw
# (configs/elevation/protocol_composites.yaml: the data and how to render it). Judged by the
# cross-validation over held-out categories of the 23:
#   python scripts/elevation/category_cv.py general_composites --categories all \
#       --config configs/elevation/protocol.yaml --config configs/elevation/general.yaml \
#       --config configs/elevation/general_composites.yaml
trainer:
  default_root_dir: runs/elevation_general_composites
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_general_composites, name: general}
data:
  init_args:
    extra_train_roots: [data/composite_train]
