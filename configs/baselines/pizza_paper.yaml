# PIZZA baseline at the paper's scale: 256 px images, one GPU.
#   python -m nope_pl fit --config configs/baselines/pizza_paper.yaml
#   python -m nope_pl test --config configs/baselines/pizza_paper.yaml --ckpt_path runs/paper/pizza/version_0/checkpoints/best.ckpt
# ImageNet initialisation (optional, nothing is downloaded): save torchvision's weights once on
# a machine that has torchvision,
#   torch.save(torchvision.models.resnet18(weights="IMAGENET1K_V1").state_dict(), "resnet18_imagenet.pth")
# and pass --model.init_args.backbone_weights_path resnet18_imagenet.pth
seed_everything: 0
trainer:
  accelerator: gpu
  devices: 1
  precision: 16-mixed
  max_steps: 100000
  val_check_interval: 5000
  check_val_every_n_epoch: null
  log_every_n_steps: 50
  num_sanity_val_steps: 0
  default_root_dir: runs/paper
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/paper, name: pizza}
    - class_path: lightning.pytorch.loggers.WandbLogger
      init_args: {save_dir: runs/paper, project: nope_pl, name: pizza_paper, offline: true}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {monitor: val/acc30, mode: max, filename: best, save_last: true,
                  enable_version_counter: false}
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint   # and every 1000 steps, so a
      init_args: {every_n_train_steps: 1000, save_top_k: 0, save_last: true,  # killed
                  enable_version_counter: false}  # job resumes (fit --ckpt_path last)
    - class_path: lightning.pytorch.callbacks.LearningRateMonitor
      init_args: {logging_interval: step}
    - class_path: nope_pl.lit.callbacks.LogProgress       # progress lines in a log
    - class_path: nope_pl.lit.callbacks.ValidationSummary
    - class_path: nope_pl.lit.callbacks.ResultsWriter
model:
  class_path: nope_pl.lit.pizza.PizzaModule
  init_args:
    rotation_head: axis_angle       # the paper's parameterisation
    hidden_dims: [512, 256]
    dropout: 0.1
    backbone_weights_path: null     # see the header for ImageNet initialisation
    lr: 1.0e-4
    weight_decay: 1.0e-4
    warmup_steps: 1000
    lr_schedule: cosine
data:
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args:
    root: data/paper
    render:
      objects_per_category: {train: 1000, novel_instances: 50, unseen: 50}
      image_size: 256
      seed: 0
      workers: 8
    image_size: 256
    batch_size: 64
    eval_batch_size: 100
    num_workers: 8
    serve_images: true
    augment:                        # colour jitter + light blur on the object only (training)
      class_path: nope_pl.data.augment.AppearanceAugmentation
