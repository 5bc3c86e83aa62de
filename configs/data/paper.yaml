# Data preset: the paper's scale, 256 px, 1000 / 50 / 100 objects per category (train / novel
# instances / unseen). On a cluster render it first, sharded (README, "Train on a cluster").
data:
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args:
    root: data/paper
    render:
      objects_per_category: {train: 1000, novel_instances: 50, unseen: 100}
      image_size: 256
      seed: 0
      workers: 16
    image_size: 256
    batch_size: 64                  # per GPU
    eval_batch_size: 125
    num_workers: 4
    serve_images: false
