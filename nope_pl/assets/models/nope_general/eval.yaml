# Evaluation config of the shipped model nope_general: `python -m nope_pl test --ckpt_path nope_general`
# uses it when no --config is given. It renders the embedded benchmark's evaluation splits
# (the same objects as every table in docs/results.md) into data/quickstart if they are missing, and
# prints Table 1 at 337 templates (benchmark setting). Pass --config to use other data.
seed_everything: 0
trainer:
  accelerator: auto
  devices: 1
  default_root_dir: runs/shipped/nope_general
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/shipped/nope_general, name: test}
  callbacks:
    - class_path: nope_pl.lit.callbacks.LogProgress
    - class_path: nope_pl.lit.callbacks.ResultsWriter
model:
  class_path: nope_pl.lit.nope.NopeModule
  init_args:
    test_template_level: 2
    test_settings: [benchmark]
    chunk_size: 256
data:
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args:
    root: data/quickstart
    render:
      objects_per_category: {novel_instances: 4, unseen: 5}
      image_size: 64
      seed: 0
      workers: 2
    image_size: 64
    eval_batch_size: 125
    serve_images: false
