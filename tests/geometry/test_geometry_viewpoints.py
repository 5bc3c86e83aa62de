"""Pins the template viewpoint grid of nope_pl.geometry.viewpoints.

Level L (paper numbering) is an icosahedron subdivided L + 1 times: 10 * 4**(L+1) + 2
directions. The upper hemisphere is CLOSED: directions on the equator (z = 0 up to
``EQUATOR_TOL``) are kept. Level 2, upper hemisphere: 337 templates (the paper's "~342"),
about 8 degrees apart. Templates are look-at cameras (no roll) and every one is a proper
rotation; relative to a reference they are ``R_template @ R_ref.T``.
"""

from __future__ import annotations

import math

import pytest
import torch
from scipy.spatial.transform import Rotation

from nope_pl.geometry import (
    assumed_reference_rotation,
    benchmark_template_rotations,
    icosphere_directions,
    is_rotation,
    look_at,
    nearest_neighbour_spacing_deg,
    reference_frame_template_rotations,
    relative_rotation,
    template_poses,
    template_rotations,
    viewpoint_directions,
)
from nope_pl.geometry.viewpoints import EQUATOR_TOL

LEVELS = [0, 1, 2, 3]
FULL_COUNT = {0: 42, 1: 162, 2: 642, 3: 2562}
UPPER_COUNT = {0: 25, 1: 89, 2: 337, 3: 1313}
EQUATOR_COUNT = {0: 8, 1: 16, 2: 32, 3: 64}


@pytest.mark.parametrize("level", LEVELS)
def test_template_counts_per_level(level):
    """Full sphere 42 / 162 / 642 / 2562, upper hemisphere 25 / 89 / 337 / 1313."""
    assert len(icosphere_directions(level)) == FULL_COUNT[level] == 10 * 4 ** (level + 1) + 2
    assert len(viewpoint_directions(level, "full")) == FULL_COUNT[level]
    assert len(viewpoint_directions(level, "upper")) == UPPER_COUNT[level]
    assert template_rotations(level).shape == (UPPER_COUNT[level], 3, 3)


@pytest.mark.parametrize("level", LEVELS)
def test_equator_rule_keeps_equator_points(level):
    """The grid is mirror symmetric about the equator and has points ON it; the upper
    hemisphere keeps them: upper = (full - equator) / 2 + equator. The pole is a template."""
    d = icosphere_directions(level, dtype=torch.float64)
    z = d[:, 2]
    on_equator = z.abs() <= EQUATOR_TOL
    assert int(on_equator.sum()) == EQUATOR_COUNT[level]
    assert float(z[on_equator].abs().max()) == 0.0  # exactly on it: the tolerance is not tuned
    assert float(z[~on_equator].abs().min()) > 0.01  # nothing just off the equator: no tuning
    # mirror symmetry z -> -z
    mirrored = d * torch.tensor([1.0, 1.0, -1.0], dtype=torch.float64)
    gap = (mirrored[:, None] - d[None]).norm(dim=-1).min(dim=1).values
    assert float(gap.max()) < 1e-12
    upper = viewpoint_directions(level, "upper", dtype=torch.float64)
    assert len(upper) == (FULL_COUNT[level] - EQUATOR_COUNT[level]) // 2 + EQUATOR_COUNT[level]
    assert bool((upper[:, 2] >= -EQUATOR_TOL).all())
    assert float(upper[:, 2].max()) == pytest.approx(1.0)  # north pole (0, 0, 1) included


@pytest.mark.parametrize("level", LEVELS)
def test_directions_are_unit_vectors(level):
    d = icosphere_directions(level, dtype=torch.float64)
    torch.testing.assert_close(d.norm(dim=-1), torch.ones(len(d), dtype=torch.float64))


def test_level2_neighbour_spacing_is_about_8_degrees():
    """Neighbouring level-2 templates are ~8 degrees apart (7.9 to 9.1 degrees, median 8.0)."""
    spacing = nearest_neighbour_spacing_deg(viewpoint_directions(2, dtype=torch.float64))
    assert spacing.shape == (337,)
    assert 7.5 < float(spacing.median()) < 8.5
    assert 7.5 < float(spacing.min()) and float(spacing.max()) < 9.5


@pytest.mark.parametrize(("level", "spacing_deg"), [(0, 31.7), (1, 15.9), (3, 4.0)])
def test_spacing_halves_per_level(level, spacing_deg):
    spacing = nearest_neighbour_spacing_deg(viewpoint_directions(level, dtype=torch.float64))
    assert float(spacing.median()) == pytest.approx(spacing_deg, abs=0.1)


@pytest.mark.parametrize("level", LEVELS)
@pytest.mark.parametrize("hemisphere", ["upper", "full"])
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_every_template_is_a_proper_rotation(level, hemisphere, dtype):
    """Including the pole template (look-at fallback) and, for "full", the south pole."""
    R = template_rotations(level, hemisphere, dtype=dtype)
    assert R.dtype == dtype
    assert bool(is_rotation(R, atol=1e-5 if dtype == torch.float32 else 1e-12).all())


def test_templates_look_at_the_object_centre_without_roll():
    """Template cameras sit at ``distance`` along their direction, the object centre on the
    optical axis, and the camera x axis horizontal (no in-plane rotation)."""
    d = viewpoint_directions(2, dtype=torch.float64)
    T = template_poses(2, distance=2.0, dtype=torch.float64)
    torch.testing.assert_close(T[:, :3, 3], torch.tensor([0, 0, 2.0]).double().expand(len(d), 3))
    torch.testing.assert_close(T[:, 2, :3], -d)  # forward = towards the centre
    off_pole = d[:, 2] < 1 - 1e-9
    assert float(T[off_pole, 0, 2].abs().max()) < 1e-12


def test_templates_are_distinct_and_rotation_spacing_bounds_direction_spacing():
    """The rotation between two templates is at least the angle between their viewing
    directions (checked with scipy), so distinct directions give distinct rotations."""
    d = viewpoint_directions(1, dtype=torch.float64)
    R = template_rotations(1, dtype=torch.float64)
    i, j = torch.triu_indices(len(d), len(d), offset=1)
    rot_angle = Rotation.from_matrix((R[i] @ R[j].transpose(-1, -2)).numpy()).magnitude()
    dir_angle = torch.acos((d[i] * d[j]).sum(-1).clamp(-1, 1)).numpy()
    assert (rot_angle >= dir_angle - 1e-9).all()
    assert rot_angle.min() > math.radians(10)


def test_benchmark_templates_are_relative_to_the_reference():
    """(B, N, 3, 3) ``R_template @ R_ref.T``; applied to the reference they give back the
    template rotations, and a reference placed at a template gives the identity there."""
    R_t = template_rotations(2, dtype=torch.float64)
    R_ref = torch.stack([R_t[17], look_at(torch.tensor([0.3, -0.4, 0.8]).double())[:3, :3]])
    R_rel = benchmark_template_rotations(R_ref, level=2)
    assert R_rel.shape == (2, 337, 3, 3) and R_rel.dtype == torch.float64
    torch.testing.assert_close(R_rel, relative_rotation(R_t.unsqueeze(0), R_ref.unsqueeze(1)))
    torch.testing.assert_close(R_rel @ R_ref.unsqueeze(1), R_t.expand(2, -1, -1, -1))
    torch.testing.assert_close(R_rel[0, 17], torch.eye(3, dtype=torch.float64))
    assert benchmark_template_rotations(R_ref[0], level=0).shape == (25, 3, 3)


def test_assumed_reference_is_on_the_equator_at_azimuth_zero():
    """Without a known pose the reference camera is at +x looking at the centre, upright:
    image right = object +y, image down = object -z, forward = object -x."""
    expected = torch.tensor([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    torch.testing.assert_close(assumed_reference_rotation(), expected)


def test_reference_frame_templates():
    """No hint: full sphere (642) around the assumed reference, which is itself a template
    (identity among the candidates). With the reference's polar angle: upper hemisphere."""
    R = reference_frame_template_rotations(2, dtype=torch.float64)
    assert R.shape == (642, 3, 3)
    assert float((R - torch.eye(3, dtype=torch.float64)).abs().amax(dim=(1, 2)).min()) < 1e-12
    assert bool(is_rotation(R).all())
    R_hint = reference_frame_template_rotations(2, ref_polar_deg=60.0, dtype=torch.float64)
    assert R_hint.shape == (337, 3, 3)
    torch.testing.assert_close(
        R_hint, benchmark_template_rotations(assumed_reference_rotation(60.0, torch.float64))
    )


def test_invalid_arguments_raise():
    with pytest.raises(ValueError):
        viewpoint_directions(2, "lower")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        icosphere_directions(7)
