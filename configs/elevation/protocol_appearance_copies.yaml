# base: configs/elevation/protocol.yaml + configs/elevation/protocol_objects500.yaml
#       + configs/elevation/protocol_composites.yaml + configs/elevation/protocol_composites_steps2x.yaml
#       + configs/elevation/read_mirror_average.yaml (the shipped `protocol` head's recipe)
# The shipped head's recipe trained on appearance-augmented views: colour jitter and blur
# (AppearanceAugmentation, the settings of protocol_appearance.yaml) applied to both views of
# every pair; the elevation label does not change. Instead of encoding augmented pixels at
# every step (about 30 min per fold on a 2-core CPU), every training view is augmented 3 times
# once and the copies are encoded and cached (data.augment_copies); each view of a pair is
# then the clean latent or one of the 3 copies. The head must read the elevation from shape
# and shading rather than from the training categories' colours. Judged by the
# cross-validation over held-out TRAINING categories (scripts/elevation/category_cv.py),
# never on the unseen ones.
#   python -m nope_pl fit --config configs/elevation/protocol.yaml \
#       --config configs/elevation/protocol_objects500.yaml --config configs/elevation/protocol_composites.yaml \
#       --config configs/elevation/protocol_composites_steps2x.yaml --config configs/elevation/read_mirror_average.yaml \
#       --config configs/elevation/protocol_appearance_copies.yaml
trainer:
  default_root_dir: runs/elevation_appearance_copies
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_appearance_copies, name: protocol}
data:
  init_args:
    serve_images: false
    augment_copies: 3
    augment:
      class_path: nope_pl.data.augment.AppearanceAugmentation
