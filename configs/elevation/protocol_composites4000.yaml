# base: configs/elevation/protocol.yaml + configs/elevation/protocol_objects500.yaml
# The shipped protocol head's recipe with twice the composites (4,000; the first 2,000 are the
# shipped recipe's): where the composites curve goes. Judged by the cross-validation over
# held-out training categories (scripts/elevation/category_cv.py).
#   python -m nope_pl render --source composite --out data/composite_train4000 --train 4000 \
#       --splits train --train-categories all --image-size 64
trainer:
  default_root_dir: runs/elevation_composites4000
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_composites4000, name: protocol}
data:
  init_args:
    extra_train_roots: [data/composite_train4000]
