# Device preset: every GPU of one node, one process per GPU (DDP), bfloat16 mixed precision.
# batch_size is per GPU: the effective batch is batch_size x GPUs x nodes.
#   python -m nope_pl fit --config configs/paper.yaml                 # (paper.yaml uses it)
trainer:
  accelerator: gpu
  devices: -1
  num_nodes: 1
  strategy: ddp
  precision: bf16-mixed
