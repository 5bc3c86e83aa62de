"""Networks as plain ``nn.Module``s, wired into training by :mod:`nope_pl.lit`.

- :mod:`~nope_pl.models.encoder`: ``FrozenEncoder``, a frozen diffusers ``AutoencoderKL``
  (the shipped small KL autoencoder or the Stable Diffusion VAE) turning images into latents.
- :mod:`~nope_pl.models.pose_embedding`: ``PoseEmbedding``, rotation (6D) -> MLP tokens.
- :mod:`~nope_pl.models.unet`: ``UNetConfig`` and ``PoseConditionedUNet``, the NOPE network.
- :mod:`~nope_pl.models.pizza`, :mod:`~nope_pl.models.resnet`: the PIZZA baseline.

Nothing is imported here, so importing one model does not pay for the others' dependencies
(diffusers is slow to import).
"""
