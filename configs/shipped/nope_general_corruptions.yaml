# base: configs/quickstart.yaml + configs/shipped/nope_general.yaml + configs/shipped/nope_general_photo.yaml
# Candidate for the shipped `nope_general` (issue #11, items 2 and 4), after `nope_general_photo`
# lost 3.5 clean points (docs/results.md, "A candidate nope_general trained for imperfect
# references"). Hypothesis: exposure gain and colour jitter on the reference alone make the
# U-Net's target ambiguous (the clean query's brightness and colour cannot be read from a
# re-exposed, re-coloured reference, so it learns to predict average ones), while mask fringe,
# noise and defocus are corruptions whose clean target is well defined. So: the same recipe
# (23 categories + the 280 real-mesh variants, references augmented) with the corruptions only.
#   python -m nope_pl fit --config configs/quickstart.yaml --config configs/shipped/nope_general.yaml \
#       --config configs/shipped/nope_general_photo.yaml --config configs/shipped/nope_general_corruptions.yaml
trainer:
  default_root_dir: runs/nope_general_corruptions
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/nope_general_corruptions, name: nope}
data:
  init_args:
    augment:
      class_path: nope_pl.data.augment.PhotoAugmentation
      init_args: {p_exposure: 0.0, p_jitter: 0.0}
