# base: configs/quickstart.yaml
# Scaling study row (docs/results.md, "Scaling study"): the quickstart recipe with 150 training
# objects per category instead of 40; everything else unchanged (same evaluation objects: they
# are seeded by split, not by the training count).
#   python -m nope_pl fit --config configs/quickstart.yaml --config configs/scaling/objects150.yaml
trainer:
  default_root_dir: runs/scaling/objects150
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/scaling/objects150, name: nope}
data:
  init_args:
    root: data/scaling_objects150
    render:
      objects_per_category: {train: 150, novel_instances: 4, unseen: 5}
      image_size: 64
      seed: 0
      workers: 2
