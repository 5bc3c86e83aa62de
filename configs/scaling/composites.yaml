# base: configs/quickstart.yaml + configs/scaling/objects500.yaml
# Scaling study row (docs/results.md, "Scaling study"): another shape family in the U-Net's
# training data. The 500-objects render of the 13 training categories plus 2,000 random upright
# composites of primitives (`render --source composite`: boxes, cylinders, cones, ellipsoids and
# lathe profiles stacked on a base, random textures; no benchmark category), the data that took
# the elevation head's held-out-category error from 17.9 to 15.3 degrees. Row
# `objects500+composites`; judged by the held-out-category cross-validation, never on the
# unseen categories (bash scripts/scaling/cv_composites.sh renders the composites first).
#   python -m nope_pl render --source composite --out data/composite_train --train 2000 \
#       --splits train --train-categories all --image-size 64
data:
  init_args:
    extra_train_roots: [data/composite_train]
