# base: configs/elevation/protocol.yaml + configs/elevation/general.yaml
#       + configs/elevation/general_composites.yaml
# The general head's recipe trained twice as long (3,000 steps, the cosine schedule stretched):
# the change that, read with the mirror average, was confirmed for the protocol head
# (docs/results.md, "The confirmation"). Judged by scripts/elevation/category_cv.py --categories all.
trainer:
  max_steps: 3000
  default_root_dir: runs/elevation_general_composites_steps2x
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_general_composites_steps2x, name: general}
