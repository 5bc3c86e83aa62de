# Pose-conditioned U-Net at the paper's scale (GPU): fields of nope_pl.models.unet.UNetConfig,
# i.e. the `unet:` init_args of nope_pl.lit.nope.NopeModule:
#   model: {class_path: nope_pl.lit.nope.NopeModule, init_args: {unet: configs/model/unet_paper.yaml}}
# SD VAE latents of 256 px images: 4 x 32 x 32. Levels 128 @ 32x32, 256 @ 16x16, 512 @ 8x8, a
# transformer block (self-attention + cross-attention to 4 pose tokens + MLP) after every
# ResBlock at every resolution.
# 77.8 M parameters, 22.6 GFLOPs per template (one forward at 4 x 32 x 32; docs/encoder.md).
latent_channels: 4
latent_size: 32
base_channels: 128
channel_mults: [1, 2, 4]
num_res_blocks: 2
conditioning: cross_attention
self_attention: true
num_heads: 8
pose_embed_dim: 512
pose_tokens: 4
pose_frequencies: 0
dropout: 0.0
norm_groups: 32
residual: false
