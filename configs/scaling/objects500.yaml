# base: configs/quickstart.yaml
# Scaling study row (docs/results.md, "Scaling study"): the quickstart recipe with 500 training
# objects per category instead of 40; everything else unchanged (same evaluation objects: they
# are seeded by split, not by the training count).
#   python -m nope_pl fit --config configs/quickstart.yaml --config configs/scaling/objects500.yaml
trainer:
  default_root_dir: runs/scaling/objects500
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/scaling/objects500, name: nope}
data:
  init_args:
    root: data/scaling_objects500
    render:
      objects_per_category: {train: 500, novel_instances: 4, unseen: 5}
      image_size: 64
      seed: 0
      workers: 2
