"""PoseConditionedUNet: shapes, pose dependence, batching, both conditioning modes, gradients."""

from pathlib import Path

import pytest
import torch
import yaml

from nope_pl.geometry import matrix_to_rotation_6d, rotation_about_axis
from nope_pl.models.pose_embedding import PoseEmbedding
from nope_pl.models.unet import PoseConditionedUNet, UNetConfig

CONFIGS = Path(__file__).parents[2] / "configs" / "model"


def tiny_config(**overrides) -> UNetConfig:
    fields = dict(
        latent_size=8,
        base_channels=16,
        channel_mults=(1, 2),
        num_res_blocks=1,
        num_heads=2,
        pose_embed_dim=32,
        pose_tokens=2,
        norm_groups=8,
    )
    return UNetConfig(**{**fields, **overrides})


def random_rotations(n: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    axis = torch.randn(n, 3, generator=g)
    angle = torch.rand(n, generator=g) * torch.pi
    return rotation_about_axis(axis, angle)


def load_config(name: str) -> UNetConfig:
    return UNetConfig(**yaml.safe_load((CONFIGS / f"unet_{name}.yaml").read_text()))


def test_cpu_config_shape():
    torch.manual_seed(0)
    model = PoseConditionedUNet(load_config("cpu"))
    latent = torch.randn(3, 4, 16, 16)
    out = model(latent, random_rotations(3))
    assert out.shape == (3, 4, 16, 16)
    assert torch.isfinite(out).all()


def test_paper_config_shape_and_size():
    torch.manual_seed(0)
    model = PoseConditionedUNet(load_config("paper"))
    assert 60e6 < model.num_parameters() < 100e6  # documented: 77.8 M
    with torch.no_grad():
        out = model(*model.example_inputs(1))
    assert out.shape == (1, 4, 32, 32)


@pytest.mark.parametrize("conditioning", ["cross_attention", "film"])
@pytest.mark.parametrize("self_attention", [True, False])
def test_output_depends_on_pose(conditioning, self_attention):
    torch.manual_seed(0)
    model = PoseConditionedUNet(
        tiny_config(conditioning=conditioning, self_attention=self_attention)
    )
    latent = torch.randn(1, 4, 8, 8).expand(4, -1, -1, -1)  # one reference, four rotations
    R = torch.cat([torch.eye(3)[None], random_rotations(3)])
    out = model(latent, R)
    for i in range(1, 4):
        assert not torch.allclose(out[0], out[i], atol=1e-4)
    # same rotation, same reference -> same prediction
    assert torch.allclose(model(latent[:1], R[1:2]), out[1:2], atol=1e-5)


def test_items_are_independent_of_their_batch():
    """A template bank runs B * N items in chunks: chunking must not change any prediction."""
    torch.manual_seed(0)
    model = PoseConditionedUNet(tiny_config()).eval()
    latent, R = torch.randn(6, 4, 8, 8), random_rotations(6)
    full = model(latent, R)
    chunked = torch.cat([model(latent[:2], R[:2]), model(latent[2:], R[2:])])
    torch.testing.assert_close(full, chunked, atol=1e-5, rtol=1e-4)


@pytest.mark.parametrize("conditioning", ["cross_attention", "film"])
def test_gradients_reach_every_parameter(conditioning):
    torch.manual_seed(0)
    model = PoseConditionedUNet(tiny_config(conditioning=conditioning))
    model(torch.randn(2, 4, 8, 8), random_rotations(2)).square().mean().backward()
    for name, p in model.named_parameters():
        assert p.grad is not None, f"{name} receives no gradient"
        assert torch.isfinite(p.grad).all(), name
    assert model.pose_embedding.mlp[0].weight.grad.abs().sum() > 0


def test_residual_adds_the_reference_latent():
    torch.manual_seed(0)
    direct = PoseConditionedUNet(tiny_config(residual=False))
    residual = PoseConditionedUNet(tiny_config(residual=True))
    residual.load_state_dict(direct.state_dict())
    latent, R = torch.randn(2, 4, 8, 8), random_rotations(2)
    torch.testing.assert_close(residual(latent, R), latent + direct(latent, R))


def test_rejects_bad_shapes():
    model = PoseConditionedUNet(tiny_config())
    with pytest.raises(ValueError, match="multiples of 2"):
        model(torch.randn(1, 4, 7, 8), torch.eye(3)[None])
    with pytest.raises(ValueError, match="R_query_ref"):
        model(torch.randn(2, 4, 8, 8), torch.eye(3)[None])


def test_flops_estimate_counts_attention():
    torch.manual_seed(0)
    without = PoseConditionedUNet(tiny_config(self_attention=False)).flops_per_item()
    with_self = PoseConditionedUNet(tiny_config(self_attention=True)).flops_per_item()
    # self-attention at 8x8 and 4x4 adds at least the two attention matmuls of each block
    assert with_self - without > 4 * 64 * 64 * 16
    assert without > 0


def test_pose_embedding_uses_the_first_two_rows():
    embedding = PoseEmbedding(embed_dim=8, num_tokens=3, num_frequencies=2)
    R = random_rotations(5)
    features = embedding.features(R)
    assert features.shape == (5, 6 * (1 + 2 * 2))
    torch.testing.assert_close(features[:, :6], R[:, :2, :].reshape(5, 6))
    torch.testing.assert_close(features[:, :6], matrix_to_rotation_6d(R))
    tokens, pooled = embedding(R)
    assert tokens.shape == (5, 3, 8) and pooled.shape == (5, 8)
    tokens_only = PoseEmbedding(embed_dim=8, num_tokens=3, pooled=False)
    assert tokens_only(R)[1] is None
