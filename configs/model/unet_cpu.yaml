# Pose-conditioned U-Net that trains in minutes on a 2-core CPU: fields of
# nope_pl.models.unet.UNetConfig (the `unet:` init_args of nope_pl.lit.nope.NopeModule), the
# same architecture as configs/quickstart.yaml.
# Embedded-encoder latents of 64 px images: 4 x 16 x 16. Levels 32 @ 16x16, 64 @ 8x8,
# 64 @ 4x4; cross-attention to 2 pose tokens after every ResBlock, no self-attention (speed).
# 1.19 M parameters, 0.123 GFLOPs per template (docs/encoder.md).
latent_channels: 4
latent_size: 16
base_channels: 32
channel_mults: [1, 2, 2]
num_res_blocks: 1
conditioning: cross_attention
self_attention: false
num_heads: 4
pose_embed_dim: 128
pose_tokens: 2
pose_frequencies: 0
dropout: 0.0
norm_groups: 8
residual: false
