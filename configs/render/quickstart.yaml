# Quickstart benchmark: ~6200 images at 64 px, rendered on a 2-core CPU in well under 2 minutes.
# python -m nope_pl render --config configs/render/quickstart.yaml
out: data/quickstart   # the dataset configs/quickstart.yaml trains on
image_size: 64
seed: 0
workers: 2
objects_per_category:
  train: 40            # x 13 training categories
  novel_instances: 4   # held-out instances of the training categories
  unseen: 5            # x 10 unseen categories
