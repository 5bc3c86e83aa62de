# base: configs/quickstart.yaml
# The shipped default model `nope_general` (pose without --ckpt): meant for users, not for the
# paper's protocol. It starts from `nope_protocol` (13 training categories) and is fine-tuned
# on all 23 procedural categories; the unseen categories' training instances are disjoint from
# the `unseen` split's objects, so its `unseen` figures measure NEW INSTANCES OF CATEGORIES IT
# HAS SEEN, not new categories (docs/results.md, "Shipped models").
#   python -m nope_pl fit --config configs/quickstart.yaml --config configs/shipped/nope_general.yaml
#   python scripts/ship_model.py nope_general runs/nope_general/nope/version_0/checkpoints/last.ckpt
trainer:
  max_steps: 1600
  val_check_interval: 800
  default_root_dir: runs/nope_general
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/nope_general, name: nope}
model:
  init_args:
    init_weights: nope_protocol     # the shipped protocol model's U-Net
    lr: 5.0e-4                      # fine-tuning: half the quickstart's rate
    warmup_steps: 50
data:
  init_args:
    root: data/general
    render:
      objects_per_category: {train: 100, novel_instances: 4, unseen: 5}
      image_size: 64
      seed: 0
      workers: 2
      train_categories: all
