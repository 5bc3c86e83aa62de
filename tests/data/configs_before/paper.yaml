# NOPE at the paper's scale (GPU cluster): 256 px renders, the Stable Diffusion VAE (4 x 32 x 32
# latents), the paper-scale U-Net, 1000 / 50 / 100 objects per category (train / novel
# instances / unseen), AdamW lr 5e-5. The same code as the quickstart.
#   python -m nope_pl render --out data/paper --objects-per-category 1000 --image-size 256 ...
#     (or let prepare_data render it; on a cluster render once on one node beforehand)
#   python -m nope_pl fit --config configs/paper.yaml                      # one node, all GPUs
#   python -m nope_pl fit --config configs/paper.yaml --trainer.num_nodes 4 # SLURM / torchrun
# The SD VAE: a local diffusers VAE directory (e.g. <sd-1.5>/vae or a download of
# stabilityai/sd-vae-ft-mse), or the hub id itself when the machine has a network.
seed_everything: 0
trainer:
  accelerator: gpu
  devices: -1
  num_nodes: 1
  strategy: ddp
  precision: bf16-mixed
  max_steps: 200000
  val_check_interval: 5000
  check_val_every_n_epoch: null
  log_every_n_steps: 50
  gradient_clip_val: 1.0
  default_root_dir: runs/paper
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/paper, name: nope}
    - class_path: lightning.pytorch.loggers.WandbLogger
      init_args: {save_dir: runs/paper, project: nope_pl, name: paper, offline: true}  # offline: false to sync
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {monitor: val/acc30, mode: max, filename: best, save_last: true,
                  enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # and every 1000 steps, so a
      init_args: {every_n_train_steps: 1000, save_top_k: 0, save_last: true,  # killed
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
    encoder: stabilityai/sd-vae-ft-mse
    unet:
      latent_channels: 4
      latent_size: 32
      base_channels: 128
      channel_mults: [1, 2, 4]
      num_res_blocks: 2
      conditioning: cross_attention
      self_attention: true
      num_heads: 8
      pose_embed_dim: 512
      pose_tokens: 4
      norm_groups: 32
    lr: 5.0e-5
    warmup_steps: 1000
    val_template_level: 0
    test_template_level: 2
    chunk_size: 512
    bank_dtype: auto  # was bfloat16; auto picks it where the machine computes it natively
data:
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args:
    root: data/paper
    render:
      objects_per_category: {train: 1000, novel_instances: 50, unseen: 100}
      image_size: 256
      seed: 0
      workers: 16
    image_size: 256
    batch_size: 64                  # per GPU
    eval_batch_size: 125
    num_workers: 4
    serve_images: false
