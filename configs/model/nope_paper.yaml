# Model preset: NOPE at the paper's scale: the Stable Diffusion VAE (4 x 32 x 32 latents; a
# local diffusers VAE directory, or the hub id on a machine with a network), the paper-size
# U-Net (unet_paper.yaml, 77.8 M parameters), AdamW lr 5e-5.
model:
  class_path: nope_pl.lit.nope.NopeModule
  init_args:
    encoder: stabilityai/sd-vae-ft-mse
    unet: unet_paper.yaml
    lr: 5.0e-5
    warmup_steps: 1000
    val_template_level: 0
    test_template_level: 2
    chunk_size: 512
    # bfloat16 where the GPU (or CPU) computes it natively, else float16 / float32
    bank_dtype: auto
