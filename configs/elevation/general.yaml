# base: configs/elevation/protocol.yaml
# Elevation head for users (paired with the shipped nope_general): the same recipe trained on
# ALL 23 categories (data/general: 100 objects per category, the unseen categories' training
# instances disjoint from the unseen split). Its "unseen" validation is therefore on new
# instances of seen categories. Reported, never used to choose anything (last step exported).
#   python -m nope_pl fit --config configs/elevation/protocol.yaml --config configs/elevation/general.yaml
trainer:
  default_root_dir: runs/elevation_general
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_general, name: general}
data:
  init_args:
    root: data/general
    render:
      objects_per_category: {train: 100, novel_instances: 4, unseen: 5}
      image_size: 64
      seed: 0
      workers: 2
      train_categories: all
