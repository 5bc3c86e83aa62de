# base: configs/quickstart.yaml + configs/shipped/nope_general.yaml
# The candidate of docs/results.md "Shipped models" (nope_general's rule of 2026-12-25): the same
# fine-tune from nope_protocol, twice as long (3,200 steps; the cosine schedule stretched with
# max_steps), nothing else changed. Judged on its data's novel instances only:
#   bash scripts/shipped/judge_general_steps2x.sh
trainer:
  max_steps: 3200
  default_root_dir: runs/nope_general_steps2x
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/nope_general_steps2x, name: nope}
