# NOPE at the paper's scale (GPU cluster): 256 px renders, the Stable Diffusion VAE (4 x 32 x 32
# latents), the paper-scale U-Net, 1000 / 50 / 100 objects per category (train / novel
# instances / unseen), AdamW lr 5e-5. The same code as the quickstart.
#   python -m nope_pl render --out data/paper --objects-per-category 1000 --image-size 256 ...
#     (or let prepare_data render it; on a cluster render once, sharded, beforehand)
#   python -m nope_pl fit --config configs/paper.yaml                      # one node, all GPUs
#   python -m nope_pl fit --config configs/paper.yaml --config configs/trainer/multinode.yaml --trainer.num_nodes 4
# The SD VAE: a local diffusers VAE directory (e.g. <sd-1.5>/vae or a download of
# stabilityai/sd-vae-ft-mse), or the hub id itself when the machine has a network.
defaults:
  - trainer/default.yaml
  - trainer/ddp.yaml                # every GPU of the node, bf16-mixed
  - data/paper.yaml
  - model/nope_paper.yaml
trainer:
  max_steps: 200000
  val_check_interval: 5000
  log_every_n_steps: 50
  num_sanity_val_steps: null       # Lightning's 2 sanity batches before a long run
  gradient_clip_val: 1.0
  default_root_dir: runs/paper
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/paper, name: nope}
    - class_path: lightning.pytorch.loggers.WandbLogger
      init_args: {save_dir: runs/paper, project: nope_pl, name: paper, offline: true}  # offline: false to sync
  callbacks:                        # the preset's list, checkpointing every 1000 steps
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {monitor: val/acc30, mode: max, filename: best, save_last: true,
                  enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {every_n_train_steps: 1000, save_top_k: 0, save_last: true,
                  enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
      init_args: {logging_interval: step}
    - class_path: lightning.pytorch.callbacks.RichProgressBar
    - class_path: nope_pl.lit.callbacks.LogProgress
    - class_path: nope_pl.lit.callbacks.ValidationSummary
    - class_path: nope_pl.lit.callbacks.ResultsWriter
