# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Training noise, not a factor (docs/results.md, "Training noise of one fold"): the same recipe
# with another training seed (weight init, the training shuffle, augmentation draws; the data,
# the folds and the validation pairs do not depend on it). Run on one recorded fold:
#   ONLY=0 bash scripts/scaling/cv_against_record.sh objects500+composites+steps4x configs/scaling/seed1.yaml
seed_everything: 1
