# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Judging mirror-symmetric composites in the U-Net's
# data"): a fourth shape family beside the stacked composites. 2,000 `bilateral` composites
# (`render --source bilateral`: random shapes mirror-symmetric across a vertical plane, their two
# ends unlike; no benchmark category), judged on held-out TRAINING categories, never on the
# unseen ones (bash scripts/scaling/cv_bilateral.sh renders them first):
#   python -m nope_pl render --source bilateral --out data/bilateral_train --train 2000 \
#       --splits train --train-categories all --image-size 64
data:
  init_args:
    extra_train_roots: [data/composite_train, data/bilateral_train]
