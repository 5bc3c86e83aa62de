# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Judging framed composites in the U-Net's data"): a
# third shape family beside the stacked composites. 2,000 `framed` composites (`render --source
# framed`: a body raised on legs, a pedestal or runners, with plates, rods and handles; no
# benchmark category) added to the U-Net's training pairs, after the stacked ones. Judged by the
# held-out-category cross-validation against `objects500+composites`, never on the unseen
# categories (bash scripts/scaling/cv_framed.sh renders them first):
#   python -m nope_pl render --source framed --out data/framed_train --train 2000 \
#       --splits train --train-categories all --image-size 64
data:
  init_args:
    extra_train_roots: [data/composite_train, data/framed_train]
