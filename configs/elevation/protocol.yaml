# Elevation head for the embedded encoder, trained on the 13 TRAINING categories only (the
# paper's protocol: the unseen categories are evaluation data). Its validation on
# novel_instances and unseen is reported, never used to choose anything (the last step is
# exported). Data: the 150-objects-per-category render of the scaling study.
#   python -m nope_pl fit --config configs/elevation/protocol.yaml
seed_everything: 0
trainer:
  accelerator: auto
  devices: 1
  max_steps: 1500
  val_check_interval: 500
  check_val_every_n_epoch: null
  log_every_n_steps: 25
  num_sanity_val_steps: 0
  default_root_dir: runs/elevation
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation, name: protocol}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {every_n_train_steps: 500, save_top_k: 0, save_last: true,
                  enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.RichProgressBar
    - class_path: nope_pl.lit.callbacks.LogProgress
    - class_path: nope_pl.lit.elevation.ExportElevationHead
model:
  class_path: nope_pl.lit.elevation.ElevationModule
  init_args:
    encoder: embedded
    head: {latent_channels: 4, width: 64, bins: 18}
    lr: 2.0e-3
    warmup_steps: 100
data:
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args:
    root: data/scaling_objects150
    render:
      objects_per_category: {train: 150, novel_instances: 4, unseen: 5}
      image_size: 64
      seed: 0
      workers: 2
    image_size: 64
    batch_size: 64
    eval_batch_size: 125
    serve_images: false
