# The embedded encoder shipped in nope_pl/assets/encoder/nope_small_kl: a small diffusers
# AutoencoderKL (widths 32/64/64 -> downsample factor 4, 4 latent channels, 0.95 M parameters)
# trained on renders of the 13 TRAINING categories only (data/encoder_train, seed 1000: other
# objects than the quickstart's data/quickstart, seed 0). docs/encoder.md has the full recipe:
#   python -m nope_pl fit --config configs/encoder/nope_small_kl.yaml
#   cp runs/encoder/nope_small_kl/version_0/export/* nope_pl/assets/encoder/nope_small_kl/
# About 15 minutes on an otherwise idle 2-core CPU (0.65 s per step with bf16 autocast, 0.9 s
# in float32: on a CPU without bf16 support use `--trainer.precision 32-true`). Result: PSNR
# 31.1 dB on novel instances, 31.0 dB on unseen categories (64 px, docs/encoder.md).
seed_everything: 0
trainer:
  accelerator: auto
  devices: 1
  precision: bf16-mixed
  max_steps: 1200
  val_check_interval: 400
  check_val_every_n_epoch: null
  log_every_n_steps: 25
  num_sanity_val_steps: 0
  default_root_dir: runs/encoder
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/encoder, name: nope_small_kl}
  callbacks:
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
      init_args: {logging_interval: step}
    - class_path: nope_pl.lit.callbacks.LogProgress       # progress lines in a log
    - class_path: nope_pl.lit.autoencoder.ExportAutoencoder
      init_args:
        dirpath: null              # <run dir>/export
        scaling_batches: 50        # scaling_factor = 1 / std of latents over 50 x 32 train images
        dtype: float16             # stored weights (1.9 MB); FrozenEncoder computes in float32
model:
  class_path: nope_pl.lit.autoencoder.AutoencoderModule
  init_args:
    block_out_channels: [32, 64, 64]
    layers_per_block: 1
    latent_channels: 4
    norm_num_groups: 32
    mid_block_add_attention: true
    l1_weight: 1.0
    l2_weight: 1.0
    edge_weight: 0.5               # L1 on image gradients (kornia): sharper silhouettes
    kl_weight: 1.0e-6              # SD-VAE-equivalent weight (KL / number of image values)
    sample_posterior: true
    lr: 1.0e-3
    weight_decay: 0.0
    warmup_steps: 100
    min_lr_ratio: 0.05
data:
  class_path: nope_pl.data.images.ImageDataModule
  init_args:
    root: data/encoder_train
    render:
      objects_per_category: {train: 100, novel_instances: 5, unseen: 5}
      image_size: 64
      seed: 1000
      workers: 2
    image_size: 64
    train_split: train             # training categories only
    val_splits: [novel_instances, unseen]
    batch_size: 32
    val_batch_size: 128
    num_workers: 0
