# Device preset: one GPU, bfloat16 mixed precision (Ampere or newer; use 16-mixed before).
#   python -m nope_pl fit --config configs/quickstart.yaml --config configs/trainer/gpu.yaml
trainer:
  accelerator: gpu
  devices: 1
  num_nodes: 1
  strategy: auto
  precision: bf16-mixed
