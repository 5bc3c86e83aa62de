# Data preset: the embedded benchmark at 64 px (13 training categories x 40 objects, novel
# instances 4, unseen categories 10 x 5), rendered by prepare_data when missing (~35 s on 2
# cores), served as cached latents (NOPE trains on latents; PIZZA needs the pixels).
data:
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args:
    root: data/quickstart
    render:
      objects_per_category: {train: 40, novel_instances: 4, unseen: 5}
      image_size: 64
      seed: 0
      workers: 2
    image_size: 64
    batch_size: 64
    eval_batch_size: 125
    serve_images: false
