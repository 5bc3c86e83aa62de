# base: configs/quickstart.yaml + configs/scaling/objects500.yaml + configs/scaling/composites.yaml
# Scaling study factor (docs/results.md, "Judging the framed and bilateral composites
# together"): both shape families that each gained +0.8 alone (framed +0.84, bilateral +0.79,
# both short of the +1.0 asked) added beside the stacked composites: 6,000 composites of three
# kinds (no benchmark category). Judged by the held-out-category cross-validation against
# `objects500+composites`, never on the unseen categories
# (bash scripts/scaling/cv_framed_bilateral.sh renders the families first if missing).
data:
  init_args:
    extra_train_roots: [data/composite_train, data/framed_train, data/bilateral_train]
