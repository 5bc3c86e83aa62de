# NOPE quickstart: renders the small embedded benchmark if missing, trains on a 2-core CPU,
# prints validation metrics on the unseen categories and keeps the best checkpoint.
#   python -m nope_pl fit --config configs/quickstart.yaml
# Then the paper's Table 1 on the same data:
#   python -m nope_pl test --config configs/quickstart.yaml --ckpt_path runs/quickstart/nope/version_0/checkpoints/best.ckpt
seed_everything: 0
trainer:
  accelerator: auto
  devices: 1
  max_steps: 2400
  val_check_interval: 800           # validate every 800 training steps...
  check_val_every_n_epoch: null     # ...counted across epochs
  log_every_n_steps: 25
  num_sanity_val_steps: 0
  default_root_dir: runs/quickstart
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/quickstart, name: nope}
    - class_path: lightning.pytorch.loggers.WandbLogger
      init_args: {save_dir: runs/quickstart, project: nope_pl, name: quickstart, offline: true}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {monitor: val/acc30, mode: max, filename: best, save_last: true,
                  enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # and every 200 steps, so a
      init_args: {every_n_train_steps: 200, save_top_k: 0, save_last: true,  # killed
                  enable_version_counter: false}  # job resumes (fit --ckpt_path last)
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
      init_args: {logging_interval: step}
    - class_path: lightning.pytorch.callbacks.RichProgressBar
    - class_path: nope_pl.lit.callbacks.LogProgress       # the same progress as lines in a log
    - class_path: nope_pl.lit.callbacks.ValidationSummary
    - class_path: nope_pl.lit.callbacks.ResultsWriter
model:
  class_path: nope_pl.lit.nope.NopeModule
  init_args:
    encoder: embedded               # the small KL autoencoder shipped in nope_pl/assets
    unet:
      latent_channels: 4
      latent_size: 16
      base_channels: 32
      channel_mults: [1, 2, 2]
      num_res_blocks: 1
      conditioning: cross_attention
      self_attention: false
      num_heads: 4
      pose_embed_dim: 128
      pose_tokens: 2
      norm_groups: 8
    lr: 1.0e-3                      # CPU budget: far fewer steps than the paper (5e-5)
    warmup_steps: 100
    cosine: true
    val_template_level: 0           # 25 templates: fast validation
    test_template_level: 2          # 337 templates: the paper's grid
    chunk_size: 256
data:
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args:
    root: data/quickstart
    render:
      objects_per_category: {train: 40, novel_instances: 4, unseen: 5}
      image_size: 64
      seed: 0
      workers: 2
    image_size: 64
    batch_size: 64
    eval_batch_size: 125
    serve_images: false             # NOPE trains on cached latents; PIZZA needs the pixels
