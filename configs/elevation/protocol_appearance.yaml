# base: configs/elevation/protocol.yaml + configs/elevation/protocol_objects500.yaml
# The protocol head trained on appearance-augmented views (colour jitter and blur, both views
# of every pair; the elevation label does not change): it must read the elevation from shape
# and shading rather than from the training categories' colours. The views are encoded on the
# fly (served pixels). Judged by the cross-validation over held-out TRAINING categories
# (scripts/elevation/category_cv.py), never on the unseen ones.
#   python -m nope_pl fit --config configs/elevation/protocol.yaml \
#       --config configs/elevation/protocol_objects500.yaml --config configs/elevation/protocol_appearance.yaml
trainer:
  default_root_dir: runs/elevation_appearance
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_appearance, name: protocol}
data:
  init_args:
    serve_images: true
    augment:
      class_path: nope_pl.data.augment.AppearanceAugmentation
