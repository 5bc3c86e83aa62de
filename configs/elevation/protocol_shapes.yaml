# base: configs/elevation/protocol.yaml + configs/elevation/protocol_objects500.yaml
# The protocol head with more shape families: the 500-objects render of the 13 training
# categories plus 6 real object meshes of the pybullet wheel (duck, bunny, teddy, 2x2 brick,
# torus, tray; 40 variants each), none of which is a benchmark category (the pybullet mug is
# left out: mug is one of the 10 unseen categories). Judged by the cross-validation over
# held-out TRAINING categories (scripts/elevation/category_cv.py), never on the unseen ones.
# The extra data, once (pybullet is not a dependency of the project):
#   pip install pybullet==3.2.7
#   python scripts/meshes/pybullet_folder.py --out data/meshes_pybullet_nomug --exclude mug_pybullet
#   python -m nope_pl render --source folder --source-root data/meshes_pybullet_nomug \
#       --out data/pybullet_nomug_train --train 40 --splits train --train-categories all --image-size 64
#   python -m nope_pl fit --config configs/elevation/protocol.yaml \
#       --config configs/elevation/protocol_objects500.yaml --config configs/elevation/protocol_shapes.yaml
trainer:
  default_root_dir: runs/elevation_shapes
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {save_dir: runs/elevation_shapes, name: protocol}
data:
  init_args:
    extra_train_roots: [data/pybullet_nomug_train]
