"""The offscreen renderer agrees with an independent pinhole camera (OpenCV K, T_cam_obj)."""

import math

import numpy as np
import pytest
import torch

from nope_pl.geometry import camera_position_from_spherical, look_at
from nope_pl.render import (
    CATEGORIES,
    TRAIN_CATEGORIES,
    UNSEEN_CATEGORIES,
    EGLUnavailableError,
    Light,
    Renderer,
    default_camera_distance,
    default_intrinsics,
    egl_available,
    sample_light,
)
from nope_pl.render.dataset import check_views, sample_views
from nope_pl.render.procedural.meshes import make_mesh, split_creases
from nope_pl.render.procedural.shapes import box, ellipsoid
from nope_pl.render.renderer import LIGHT_BOUNDS

_OK, _WHY = egl_available()
pytestmark = pytest.mark.skipif(not _OK, reason=f"EGL unavailable: {_WHY[:200]}")


def _plain_mesh(geom, colour=(0.6, 0.5, 0.4)):
    v, f, n, _ = split_creases(geom.vertices, geom.faces)
    return make_mesh(v, f, n, np.tile(colour, (len(v), 1)))


def _poses(az_deg, polar_deg, distance=None):
    az = torch.tensor([math.radians(a) for a in az_deg], dtype=torch.float64)
    po = torch.tensor([math.radians(p) for p in polar_deg], dtype=torch.float64)
    return look_at(camera_position_from_spherical(az, po, distance or default_camera_distance()))


def _raycast_box(T, K, half, H, W):
    """Independent pinhole ray casting of an axis-aligned box: depth (H, W), 0 = miss."""
    R, t = T[:3, :3], T[:3, 3]
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    rays_cam = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(K).T  # z component 1
    origin = -R.T @ t
    d = rays_cam @ R  # object-frame directions (R.T @ ray for each ray)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (-half - origin) / d
        t1 = (half - origin) / d
    t_near = np.nanmax(np.minimum(t0, t1), axis=-1)
    t_far = np.nanmin(np.maximum(t0, t1), axis=-1)
    hit = (t_near <= t_far) & (t_far > 0)
    return np.where(hit, t_near, 0.0)  # camera z = ray parameter (rays have z = 1)


def test_box_mask_and_depth_match_ray_casting():
    half = np.array([0.3, 0.2, 0.12])
    mesh = _plain_mesh(box(2 * half))
    T = _poses([20, 110, 250], [35, 70, 88]).numpy()
    S = 64
    K = default_intrinsics(S).numpy()
    with Renderer(S) as r:
        out = r.render(mesh, T, K)
    for i in range(len(T)):
        ref = _raycast_box(T[i], K, half, S, S)
        ref_mask = ref > 0
        mismatch = (ref_mask != out.mask[i]).sum()
        assert mismatch <= 0.01 * ref_mask.sum() + 2, f"view {i}: {mismatch} pixels differ"
        both = ref_mask & out.mask[i]
        err = np.abs(out.depth[i][both] - ref[both])
        assert np.median(err) < 1e-4 and err.max() < 2e-3
        assert (out.depth[i][~out.mask[i]] == 0).all()


def test_surface_points_project_inside_the_mask_and_not_behind_the_depth():
    """Every surface point, projected with K [R | t], lands on the mask; the rendered depth
    there is never farther than the point (the nearest surface wins)."""
    obj = CATEGORIES["chair"].generate(3)
    pts = np.asarray(obj.mesh.sample(4000, seed=0))
    S = 96
    K = default_intrinsics(S).numpy()
    T = sample_views(11)[:4].numpy()
    with Renderer(S) as r:
        out = r.render(obj.mesh, T, K)
    for i in range(len(T)):
        cam = pts @ T[i, :3, :3].T + T[i, :3, 3]
        uv = cam @ K.T
        uv = uv[:, :2] / uv[:, 2:]
        px = np.clip(np.round(uv).astype(int), 0, S - 1)
        # dilate the mask and take the 3x3 minimum depth: silhouettes are half a pixel wide
        pad_m = np.pad(out.mask[i], 1)
        dil = np.zeros_like(out.mask[i])
        depth = np.where(out.mask[i], out.depth[i], np.inf)
        pad_d = np.pad(depth, 1, constant_values=np.inf)
        dmin = np.full_like(depth, np.inf)
        for dy in range(3):
            for dx in range(3):
                dil |= pad_m[dy : dy + S, dx : dx + S]
                dmin = np.minimum(dmin, pad_d[dy : dy + S, dx : dx + S])
        inside = dil[px[:, 1], px[:, 0]]
        assert inside.mean() > 0.999, f"view {i}: {np.sum(~inside)} points off the mask"
        assert (dmin[px[:, 1], px[:, 0]] <= cam[:, 2] + 0.02).mean() > 0.995


def test_object_centre_projects_to_the_image_centre():
    sphere = _plain_mesh(ellipsoid((0, 0, 0), 0.3, rings=24, sections=48))
    S = 63
    K = default_intrinsics(S)
    T = _poses([0, 77, 190, 300], [5, 40, 75, 90])
    with Renderer(S) as r:
        mask = r.render(sphere, T, K).mask
    for m in mask:
        v, u = np.nonzero(m)
        assert abs(u.mean() - (S - 1) / 2) < 0.2 and abs(v.mean() - (S - 1) / 2) < 0.2
    centre = (K.numpy() @ T[:, :3, 3].numpy().T).T
    np.testing.assert_allclose(centre[:, :2] / centre[:, 2:], (S - 1) / 2, atol=1e-9)


def test_image_up_is_object_up():
    """No roll: a point above the centre (object +z) appears above it in the image (-v)."""
    mesh = _plain_mesh(box([0.1, 0.1, 0.1], (0, 0, 0.35)))
    S = 64
    T = _poses([0, 120, 240], [60, 80, 89])
    with Renderer(S) as r:
        mask = r.render(mesh, T, default_intrinsics(S)).mask
    for m in mask:
        v, _ = np.nonzero(m)
        assert v.mean() < (S - 1) / 2 - 5


def test_rgba_has_transparent_background_and_antialiased_edges(renderer64):
    obj = CATEGORIES["mug"].generate(0)
    K = default_intrinsics(64)
    T = sample_views(3)[:2]
    out = renderer64.render(obj.mesh, T, K)
    assert out.rgba.shape == (2, 64, 64, 4) and out.rgba.dtype == np.uint8
    assert out.depth.dtype == np.float32 and out.mask.dtype == bool
    alpha = out.rgba[..., 3]
    assert (alpha[~out.mask] < 255).all() and (alpha[:, 0, 0] == 0).all()
    assert ((alpha > 0) & (alpha < 255)).sum() > 20  # anti-aliased silhouette
    with Renderer(64, supersample=1) as hard:
        a1 = hard.render(obj.mesh, T, K).rgba[..., 3]
    assert set(np.unique(a1)) <= {0, 255}
    # the object's colours are not grey: a procedural texture with several colours shows
    rgb = out.rgba[..., :3][out.mask].reshape(-1, 3).astype(int)
    assert len(np.unique(rgb // 32, axis=0)) >= 3


def test_unbatched_pose_numpy_inputs_and_no_depth(renderer64):
    mesh = CATEGORIES["table"].generate(1).mesh
    T = sample_views(5)[0].numpy()
    K = default_intrinsics(64).numpy()
    out = renderer64.render(mesh, T, K)
    assert out.rgba.shape == (64, 64, 4) and out.depth.shape == (64, 64)
    fast = renderer64.render(mesh, T, K, compute_depth=False)
    assert fast.depth is None
    np.testing.assert_array_equal(fast.rgba, out.rgba)
    assert (fast.mask != out.mask).mean() < 0.02
    with pytest.raises(ValueError):
        renderer64.render(mesh, T[:3], K)


def test_sampled_lights_stay_in_bounds_and_change_shading(renderer64):
    rng = np.random.default_rng(0)
    for _ in range(200):
        light = sample_light(rng)
        d = np.asarray(light.direction)
        assert abs(np.linalg.norm(d) - 1) < 1e-9
        assert d[2] < 0 and d[1] < 0  # from the camera side, from above
        assert LIGHT_BOUNDS["ambient"][0] <= light.ambient <= LIGHT_BOUNDS["ambient"][1]
        assert LIGHT_BOUNDS["diffuse"][0] <= light.diffuse <= LIGHT_BOUNDS["diffuse"][1]
    mesh = CATEGORIES["sofa"].generate(0).mesh
    T, K = sample_views(0)[:1], default_intrinsics(64)
    a = renderer64.render(mesh, T, K, light=Light(direction=(-0.5, -0.5, -0.7))).rgba
    b = renderer64.render(mesh, T, K, light=Light(direction=(0.7, -0.2, -0.7))).rgba
    assert np.abs(a.astype(int) - b.astype(int)).mean() > 1


@pytest.mark.parametrize("name", (*TRAIN_CATEGORIES, *UNSEEN_CATEGORIES))
def test_every_category_renders_in_frame(renderer64, name):
    obj = CATEGORIES[name].generate(0)
    out = renderer64.render(obj.mesh, sample_views(1), default_intrinsics(64), compute_depth=False)
    check_views(out.mask, obj.obj_id if hasattr(obj, "obj_id") else name)


def test_bottle_appearance_is_symmetric_about_z_and_a_mug_is_not(renderer64):
    """Turning the camera 90 deg about +z (10 lathe sections) leaves a bottle's image as it
    was; a mug shows its handle and decal elsewhere."""
    K = default_intrinsics(64)
    T = _poses([30, 120], [60, 60])
    for name, symmetric in (("bottle", True), ("mug", False)):
        rgba = renderer64.render(CATEGORIES[name].generate(2).mesh, T, K).rgba.astype(int)
        diff = np.abs(rgba[0] - rgba[1]).mean()
        assert (diff < 0.5) if symmetric else (diff > 3), (name, diff)


def test_missing_egl_raises_a_clear_error_with_the_install_hint(monkeypatch):
    import moderngl

    def broken(*args, **kwargs):
        raise RuntimeError("libEGL.so.1: cannot open shared object file")

    monkeypatch.setattr(moderngl, "create_context", broken)
    with pytest.raises(EGLUnavailableError, match="libegl1 libgl1"):
        Renderer(32).__enter__()
