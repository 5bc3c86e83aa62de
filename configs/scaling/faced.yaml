# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml + configs/scaling/framed_bilateral.yaml
# Scaling study factor (docs/results.md, "Judging faced composites"): a fifth shape family
# beside the three kinds of composites, for the front/back flips (a quarter of the top-1
# answers on categories never seen). 2,000 `faced` composites (`render --source faced`: plain
# bodies whose outline is the same from the front and from behind, the front told by its
# details: panels, cones, grilles, knobs, handles), no benchmark category. Judged by the
# held-out-category cross-validation against the recorded folds of
# `objects500+composites+steps4x+framed_bilateral`, never on the unseen categories
# (bash scripts/scaling/cv_steps4x_faced.sh renders the families first if missing).
data:
  init_args:
    extra_train_roots: [data/composite_train, data/framed_train, data/bilateral_train, data/faced_train]
