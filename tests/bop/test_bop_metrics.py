"""BOP errors against hand-computed cases: identity -> 0; a known translation offset -> a known
MSSD and MSPD; a symmetric object rotated by its symmetry -> 0; VSD of identical depths -> 0,
of disjoint silhouettes -> 1, of a known partial overlap -> the share by hand."""

import math

import numpy as np
import pytest

from nope_pl.bop.metrics import mspd, mssd, symmetry_transforms, to_project_symmetry, vsd

CUBE = np.array([[x, y, z] for x in (-50, 50) for y in (-50, 50) for z in (-50, 50)], float)
K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
GT = (np.eye(3), np.array([0.0, 0.0, 1000.0]))


def rot_z(deg):
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def test_identity_pose_has_zero_error():
    assert mssd(GT, GT, CUBE) == 0 and mspd(GT, GT, CUBE, K) == 0


def test_a_known_translation_offset_gives_a_known_mssd_and_mspd():
    est = (np.eye(3), GT[1] + np.array([3.0, 4.0, 0.0]))  # 5 mm sideways
    assert mssd(est, GT, CUBE) == pytest.approx(5.0)
    # sideways at depth z moves a point by f * 3 / z, f * 4 / z pixels: largest for the near face
    near = 1000.0 - 50.0
    assert mspd(est, GT, CUBE, K) == pytest.approx(500.0 * 5.0 / near)


def test_a_rotation_error_without_symmetry_is_the_largest_point_displacement():
    est = (rot_z(90), GT[1])
    # a corner at radius 50 sqrt(2) in the xy plane moves by sqrt(2) * radius = 100 mm
    assert mssd(est, GT, CUBE) == pytest.approx(100.0)


def test_a_symmetric_object_rotated_by_its_symmetry_has_zero_error():
    info = {"symmetries_discrete": [np.block([[rot_z(a), np.zeros((3, 1))], [np.zeros((1, 3)), 1]]).ravel().tolist()
                                    for a in (90, 180, 270)]}
    syms = symmetry_transforms(info)
    assert len(syms) == 4
    est = (rot_z(90), GT[1])
    assert mssd(est, GT, CUBE, syms) == pytest.approx(0, abs=1e-9)
    assert mspd(est, GT, CUBE, K, syms) == pytest.approx(0, abs=1e-6)
    rec = to_project_symmetry(info)
    assert rec.kind == "discrete" and rec.order == 4 and abs(rec.axis[2]) == pytest.approx(1)


def test_continuous_symmetry_is_sampled_and_mapped():
    info = {"symmetries_continuous": [{"axis": [0, 0, 1], "offset": [0, 0, 0]}]}
    syms = symmetry_transforms(info, max_sym_disc_step=0.01)
    assert len(syms) == math.ceil(math.pi / 0.01)
    cylinder = np.array([[50 * math.cos(a), 50 * math.sin(a), z]
                         for a in np.linspace(0, 2 * math.pi, 36, endpoint=False) for z in (-20, 20)])
    est = (rot_z(37.0), GT[1])
    # the nearest sample is at most half a step (pi / 315 rad) away: <= 50 * that in mm
    assert mssd(est, GT, cylinder, syms) <= 50 * (2 * math.pi / len(syms)) / 2 + 1e-6
    assert to_project_symmetry(info).kind == "continuous"
    assert to_project_symmetry({}).kind == "none"


def test_two_axis_symmetry_is_not_forced_into_one_record():
    flip_x = np.diag([1.0, -1, -1])
    flip_y = np.diag([-1.0, 1, -1])
    info = {"symmetries_discrete": [np.block([[R, np.zeros((3, 1))], [np.zeros((1, 3)), 1]]).ravel().tolist()
                                    for R in (flip_x, flip_y)]}
    assert to_project_symmetry(info) is None


def test_vsd_cases_by_hand():
    test = np.full((10, 10), 2000.0)  # a far wall
    obj = np.zeros((10, 10))
    obj[2:6, 2:6] = 1000.0  # 16 px square
    assert vsd(obj, obj, test) == [0.0]
    other = np.zeros((10, 10))
    other[6:10, 6:10] = 1000.0
    assert vsd(other, obj, test) == [1.0]  # disjoint: nothing right
    shifted = np.zeros((10, 10))
    shifted[2:6, 4:8] = 1000.0  # overlaps 8 of the 16 px; union 24
    assert vsd(shifted, obj, test)[0] == pytest.approx(1 - 8 / 24)
    deeper = obj.copy()
    deeper[deeper > 0] += 30.0  # same silhouette, 30 mm off in depth: wrong for tau 20, right for 40
    assert vsd(deeper, obj, test, taus=(20.0, 40.0)) == [1.0, 0.0]
    occluder = test.copy()
    occluder[2:6, 2:4] = 500.0  # a nearer object hides half the square: invisible in both
    assert vsd(shifted, obj, occluder)[0] == pytest.approx(1 - 8 / 16)
