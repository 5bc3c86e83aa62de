# Paper-scale benchmark (NOPE, CVPR 2024 protocol): 256 px, 1000 / 50 / 100 objects per category,
# 5 reference + 5 query views each (~144k images). Meant for a cluster node; raise workers.
# python -m nope_pl render --config configs/render/paper.yaml --workers 32
out: data/paper
image_size: 256
seed: 0
workers: 8
objects_per_category:
  train: 1000
  novel_instances: 50
  unseen: 100
