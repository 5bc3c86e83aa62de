# Trainer preset shared by the NOPE experiments: step-counted validation, logging, the
# checkpoints that make `fit --ckpt_path last` resume (every 200 steps), progress on a
# terminal (rich) and as lines in a log file. Compose with a device preset (cpu / gpu / ddp /
# multinode) and an experiment file (configs/quickstart.yaml states only what differs).
seed_everything: 0
trainer:
  check_val_every_n_epoch: null     # validation every val_check_interval steps, across epochs
  log_every_n_steps: 25
  num_sanity_val_steps: 0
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
