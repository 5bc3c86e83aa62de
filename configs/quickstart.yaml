# NOPE quickstart: renders the small embedded benchmark if missing, trains on a 2-core CPU,
# prints validation metrics on the unseen categories and keeps the best checkpoint.
#   python -m nope_pl fit --config configs/quickstart.yaml
# Then the paper's Table 1 on the same data:
#   python -m nope_pl test --config configs/quickstart.yaml --ckpt_path runs/quickstart/nope/version_0/checkpoints/best.ckpt
# Composed on presets (later entries and this file override earlier ones):
defaults:
  - trainer/default.yaml            # validation by steps, checkpoints every 200 steps, progress
  - data/quickstart.yaml            # the embedded benchmark, 64 px, cached latents
  - model/nope_cpu.yaml             # embedded encoder + CPU U-Net, lr 1e-3 cosine
trainer:
  accelerator: auto                 # a GPU if there is one (or add configs/trainer/cpu.yaml)
  devices: 1
  max_steps: 2400
  val_check_interval: 800           # validate every 800 training steps
  default_root_dir: runs/quickstart
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/quickstart, name: nope}
    - class_path: lightning.pytorch.loggers.WandbLogger
      init_args: {save_dir: runs/quickstart, project: nope_pl, name: quickstart, offline: true}
