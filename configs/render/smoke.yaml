# Smallest useful dataset (CI smoke tests, debugging): one object per category, 32 px.
out: data/smoke
image_size: 32
seed: 0
workers: 1
objects_per_category:
  train: 1
  novel_instances: 1
  unseen: 1
