# Prior-only baselines on the quickstart data: what a model that ignores the images scores
# (the floor of Table 1 and Table 2, docs/results.md). Nothing to train; no checkpoint:
#   python -m nope_pl test --config configs/baselines/prior_quickstart.yaml
#   python -m nope_pl test --config configs/baselines/prior_quickstart.yaml --model.init_args.kind random_template
seed_everything: 0
trainer:
  accelerator: cpu                  # nothing to compute
  devices: 1
  default_root_dir: runs/quickstart
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/quickstart, name: prior}
  callbacks:
    - class_path: nope_pl.lit.callbacks.ResultsWriter
model:
  class_path: nope_pl.lit.prior.PriorBaselineModule
  init_args:
    kind: identity                  # or random_template (benchmark grid, level 2)
    template_level: 2
    seed: 0
data:                               # as configs/quickstart.yaml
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
    serve_images: false
