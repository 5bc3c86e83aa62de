"""FrozenEncoder: loading (local dir, subfolder, embedded asset), frozen eval, config constants."""

import pytest
import torch
from diffusers import AutoencoderKL

from nope_pl.models import encoder as encoder_module
from nope_pl.models.encoder import FrozenEncoder, embedded_encoder_dir


def tiny_vae(scaling_factor: float = 0.37, seed: int = 0) -> AutoencoderKL:
    torch.manual_seed(seed)
    return AutoencoderKL(
        down_block_types=("DownEncoderBlock2D",) * 2,
        up_block_types=("UpDecoderBlock2D",) * 2,
        block_out_channels=(8, 16),
        layers_per_block=1,
        latent_channels=4,
        norm_num_groups=8,
        scaling_factor=scaling_factor,
    )


@pytest.fixture
def vae_dir(tmp_path):
    tiny_vae().save_pretrained(tmp_path / "vae")
    return tmp_path / "vae"


def test_loads_local_dir_and_scales_by_config(vae_dir):
    encoder = FrozenEncoder(str(vae_dir))
    assert encoder.scaling_factor == pytest.approx(0.37)
    assert encoder.downsample_factor == 2
    assert encoder.latent_shape(16) == (4, 8, 8)
    images = torch.rand(2, 3, 16, 16)
    latents = encoder.encode(images)
    reference = tiny_vae().eval()
    with torch.no_grad():
        expected = reference.encode(images * 2 - 1).latent_dist.mode() * 0.37
    torch.testing.assert_close(latents, expected)
    assert encoder.decode(latents).shape == (2, 3, 16, 16)
    decoded = encoder.decode(latents)
    assert decoded.min() >= 0 and decoded.max() <= 1


def test_subfolder(tmp_path):
    tiny_vae(scaling_factor=0.5).save_pretrained(tmp_path / "pipeline" / "vae")
    assert FrozenEncoder(str(tmp_path / "pipeline"), subfolder="vae").scaling_factor == 0.5


def test_stays_frozen_and_in_eval(vae_dir):
    encoder = FrozenEncoder(str(vae_dir))
    encoder.train()
    assert not encoder.training
    assert all(not m.training for m in encoder.modules())
    assert all(not p.requires_grad for p in encoder.parameters())
    images = torch.rand(1, 3, 16, 16, requires_grad=True)
    assert not encoder.encode(images).requires_grad
    # inside a parent module, parent.train() must not switch the encoder to training either
    parent = torch.nn.Sequential(encoder)
    parent.train()
    assert not encoder.vae.training


def test_fingerprint_tracks_weights_not_location(tmp_path, vae_dir):
    tiny_vae().save_pretrained(tmp_path / "copy")
    a, b = FrozenEncoder(str(vae_dir)), FrozenEncoder(str(tmp_path / "copy"))
    assert a.fingerprint == b.fingerprint
    with torch.no_grad():
        b.vae.decoder.conv_out.bias.add_(1e-3)
    assert a.fingerprint != b.fingerprint
    tiny_vae(scaling_factor=0.5).save_pretrained(tmp_path / "rescaled")
    assert FrozenEncoder(str(tmp_path / "rescaled")).fingerprint != a.fingerprint


def test_clear_errors(monkeypatch, tmp_path):
    with pytest.raises(FileNotFoundError, match="pretrained='./no/such/dir'"):
        FrozenEncoder("./no/such/dir")
    monkeypatch.setattr(encoder_module, "_hub_reachable", lambda *a, **k: False)
    with pytest.raises(FileNotFoundError, match="pretrained='someone/some-vae'.*unreachable"):
        FrozenEncoder("someone/some-vae")
    with pytest.raises(ValueError, match="dtype"):
        FrozenEncoder("embedded", dtype="float64")


@pytest.mark.skipif(not (embedded_encoder_dir() / "config.json").is_file(), reason="no asset")
def test_embedded_encoder():
    encoder = FrozenEncoder()
    assert encoder.downsample_factor == 4
    assert encoder.latent_shape(64) == (4, 16, 16)
    assert encoder.scaling_factor != 0.18215  # computed from the training renders
    # a centred grey disc on black, roughly what a render looks like
    yy, xx = torch.meshgrid(torch.arange(64), torch.arange(64), indexing="ij")
    disc = (((yy - 32) ** 2 + (xx - 32) ** 2) < 18**2).float()
    image = torch.stack([0.8 * disc, 0.5 * disc, 0.3 * disc])[None]
    latents = encoder.encode(image)
    assert latents.shape == (1, 4, 16, 16)
    assert 0.2 < latents.std() < 5  # scaled to roughly unit variance
    mse = (encoder.decode(latents) - image).square().mean()
    assert -10 * torch.log10(mse) > 20  # PSNR in dB


@pytest.mark.skipif(not (embedded_encoder_dir() / "config.json").is_file(), reason="no asset")
def test_embedded_latent_distance_grows_with_viewpoint_angle():
    """What makes a latent useful for NOPE's L2 template matching: nearby views, nearby latents.

    One object of an UNSEEN category, cameras at 60 degrees polar angle, azimuth 0..40 degrees:
    the latent distance to the azimuth-0 view grows with the angle.
    """
    from nope_pl.geometry import camera_position_from_spherical, look_at
    from nope_pl.render import (
        Light,
        Renderer,
        default_camera_distance,
        default_intrinsics,
        egl_available,
        load_record_mesh,
    )

    ok, why = egl_available()
    if not ok:
        pytest.skip(why)
    mesh = load_record_mesh(
        {"mesh_source": {"kind": "procedural", "category_name": "mug", "seed": 3}}
    )
    azimuth_deg = torch.tensor([0.0, 5.0, 10.0, 20.0, 40.0], dtype=torch.float64)
    polar = torch.full_like(azimuth_deg, 60.0).deg2rad()
    T = look_at(
        camera_position_from_spherical(azimuth_deg.deg2rad(), polar, default_camera_distance())
    )
    with Renderer(64) as renderer:
        rgba = renderer.render(
            mesh, T, default_intrinsics(64), light=Light(), compute_depth=False
        ).rgba
    t = torch.from_numpy(rgba).permute(0, 3, 1, 2).float() / 255
    latents = FrozenEncoder().encode(t[:, :3] * t[:, 3:4])
    distance = (latents[1:] - latents[:1]).flatten(1).norm(dim=1)
    assert (distance[1:] > distance[:-1]).all(), distance
