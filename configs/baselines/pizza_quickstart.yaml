# PIZZA baseline at NOPE's quickstart budget: the same data as configs/quickstart.yaml, the same
# batch size (64 pairs), number of steps (2,400), warm-up and cosine schedule, so both models see
# exactly the same training pairs. Images are served (PIZZA regresses from pixels), 64 px.
# ~27 minutes on a 2-core CPU (0.65 s per step; NOPE trains on cached latents at 0.23 s).
#   python -m nope_pl fit --config configs/baselines/pizza_quickstart.yaml
# Then the same evaluation as NOPE (Table 1; PIZZA's top-3/top-5 equal its top-1):
#   python -m nope_pl test --config configs/baselines/pizza_quickstart.yaml --ckpt_path runs/quickstart/pizza/version_0/checkpoints/best.ckpt
seed_everything: 0
trainer:
  accelerator: auto
  devices: 1
  max_steps: 2400                   # as NOPE's quickstart
  val_check_interval: 800           # validate every 800 training steps...
  check_val_every_n_epoch: null     # ...counted across epochs
  log_every_n_steps: 25
  num_sanity_val_steps: 0
  default_root_dir: runs/quickstart
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/quickstart, name: pizza}
    - class_path: lightning.pytorch.loggers.WandbLogger
      init_args: {save_dir: runs/quickstart, project: nope_pl, name: pizza_quickstart, offline: true}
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
  class_path: nope_pl.lit.pizza.PizzaModule
  init_args:
    rotation_head: axis_angle       # the paper's; "6d" is the continuous alternative
    hidden_dims: [512, 256]
    dropout: 0.0
    backbone_weights_path: null     # optional local torchvision resnet18 state dict (ImageNet)
    lr: 1.0e-3                      # from scratch, short CPU run
    weight_decay: 1.0e-4
    warmup_steps: 100
    lr_schedule: cosine
data:                               # as configs/quickstart.yaml, but serving pixels
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args:
    root: data/quickstart
    render:
      objects_per_category: {train: 40, novel_instances: 4, unseen: 5}
      image_size: 64
      seed: 0
      workers: 2
    image_size: 64
    batch_size: 64                  # as NOPE's quickstart
    eval_batch_size: 125
    serve_images: true              # PIZZA regresses from pixels
