# Model preset: NOPE with the embedded encoder and the CPU U-Net (unet_cpu.yaml, 1.19 M
# parameters), the CPU learning-rate budget (far fewer steps than the paper's 5e-5).
model:
  class_path: nope_pl.lit.nope.NopeModule
  init_args:
    encoder: embedded               # the small KL autoencoder shipped in nope_pl/assets
    unet: unet_cpu.yaml
    lr: 1.0e-3
    warmup_steps: 100
    cosine: true
    val_template_level: 0           # 25 templates: fast validation
    test_template_level: 2          # 337 templates: the paper's grid
    chunk_size: 256
