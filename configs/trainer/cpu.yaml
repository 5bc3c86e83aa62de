# Device preset: the CPU, one process, float32 (e.g. to keep a GPU machine's GPU out of it).
#   python -m nope_pl fit --config configs/quickstart.yaml --config configs/trainer/cpu.yaml
trainer:
  accelerator: cpu
  devices: 1
  num_nodes: 1
  strategy: auto
  precision: 32-true
