# base: configs/elevation/protocol.yaml + configs/elevation/protocol_objects500.yaml
#       + configs/elevation/protocol_composites.yaml
# The shipped protocol head's recipe trained twice as long (3,000 steps instead of 1,500, the
# cosine schedule stretched): on three of the four cross-validation folds the held-out error
# was still falling at the last step. Judged by scripts/elevation/category_cv.py.
trainer:
  max_steps: 3000
  default_root_dir: runs/elevation_composites_steps2x
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_composites_steps2x, name: protocol}
