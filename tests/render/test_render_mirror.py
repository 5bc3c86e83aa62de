"""Mirrored datasets (`python -m nope_pl mirror`): a flipped view is an exact view of the mirror.

Conventions pinned here: the flipped image's pose is ``S R M`` with ``S = diag(-1, 1, 1)``
(camera x negated) and ``M = diag(1, -1, 1)`` (object reflected across x-z, +z up kept);
pixel ``u`` maps to ``W - 1 - u`` (pixel centres at integers).
"""

import json

import numpy as np
import pytest
import torch
import trimesh

from nope_pl.cli import main as cli_main
from nope_pl.data.dataset import TrainPairDataset, read_split
from nope_pl.data.format import METADATA_NAME, POSES_NAME, object_dir, view_image_path
from nope_pl.data.validate import check_dataset
from nope_pl.geometry import camera_polar_deg, relative_rotation, sample_upper_hemisphere_poses
from nope_pl.render import egl_available, load_record_mesh, render_dataset
from nope_pl.render.mirror import (
    CAMERA_FLIP,
    OBJECT_MIRROR,
    MirrorError,
    mirror_dataset,
    mirror_intrinsics,
    mirror_pose,
    mirror_record,
)
from nope_pl.render.renderer import default_intrinsics

_OK, _WHY = egl_available()
needs_gl = pytest.mark.skipif(not _OK, reason=f"EGL unavailable: {_WHY[:200]}")


def _poses(n=16, seed=0) -> np.ndarray:
    g = torch.Generator().manual_seed(seed)
    return sample_upper_hemisphere_poses(n, 2.0, generator=g).numpy()


def _project(X, T, K):
    """Pinhole projection written out (independent of the module under test)."""
    cam = X @ T[:3, :3].T + T[:3, 3]
    uvw = cam @ K.T
    return uvw[:, :2] / uvw[:, 2:]


def test_the_mirrored_pose_projects_the_mirrored_object_onto_the_flipped_pixels():
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.4, 0.4, (50, 3))
    W = 64
    K = default_intrinsics(W).numpy()
    K_m = mirror_intrinsics(K, W)
    for T in _poses():
        uv = _project(X, T, K)
        uv_m = _project(X @ OBJECT_MIRROR.T, mirror_pose(T), K_m)
        np.testing.assert_allclose(uv_m[:, 0], W - 1 - uv[:, 0], atol=1e-9)
        np.testing.assert_allclose(uv_m[:, 1], uv[:, 1], atol=1e-9)


def test_the_mirrored_camera_stays_a_benchmark_camera():
    T = _poses()
    T_m = mirror_pose(T)
    R, R_m = T[:, :3, :3], T_m[:, :3, :3]
    np.testing.assert_allclose(R_m @ R_m.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R_m), 1.0, atol=1e-9)  # a rotation, not a reflection
    # same elevation, camera centre reflected, no roll (the camera's x axis stays horizontal)
    np.testing.assert_allclose(camera_polar_deg(torch.from_numpy(R_m)),
                               camera_polar_deg(torch.from_numpy(R)), atol=1e-6)
    c = -np.einsum("nji,nj->ni", R, T[:, :3, 3])
    c_m = -np.einsum("nji,nj->ni", R_m, T_m[:, :3, 3])
    np.testing.assert_allclose(c_m, c @ OBJECT_MIRROR.T, atol=1e-9)
    np.testing.assert_allclose(R_m[:, 0, 2], 0.0, atol=1e-9)
    # relative rotations: conjugated by the camera flip
    rel = relative_rotation(torch.from_numpy(R[1:]), torch.from_numpy(R[:1])).numpy()
    rel_m = relative_rotation(torch.from_numpy(R_m[1:]), torch.from_numpy(R_m[:1])).numpy()
    np.testing.assert_allclose(rel_m, CAMERA_FLIP @ rel @ CAMERA_FLIP, atol=1e-9)
    # mirroring twice gives the pose back
    np.testing.assert_allclose(mirror_pose(T_m), T, atol=1e-12)


def test_records_name_the_mirror_and_reflect_the_symmetry_axis():
    record = {"category": "03797390", "category_name": "mug", "obj_id": "mug_7", "diameter": 1.0,
              "symmetry": {"kind": "discrete", "axis": [0.0, 1.0, 0.0], "order": 2},
              "mesh_source": {"kind": "procedural", "category_name": "mug", "seed": 7}}
    m = mirror_record(record)
    assert m["obj_id"] == "mug_7_mirror" and m["category_name"] == "mug"
    assert m["mesh_source"] == {"kind": "mirror", "of": record["mesh_source"]}
    assert m["symmetry"] == {"kind": "discrete", "axis": [0.0, -1.0, 0.0], "order": 2}
    assert record["obj_id"] == "mug_7"  # the source record is left alone


def _l_shape() -> trimesh.Trimesh:
    """An object with no mirror symmetry: a bar along x with a post at one end, a foot in +y."""
    parts = [trimesh.creation.box((0.8, 0.15, 0.15)),
             trimesh.creation.box((0.15, 0.15, 0.6)), trimesh.creation.box((0.15, 0.5, 0.15))]
    parts[1].apply_translation((0.35, 0, 0.3))
    parts[2].apply_translation((-0.35, 0.25, 0))
    mesh = trimesh.util.concatenate(parts)
    mesh.visual.vertex_colors = np.tile([180, 120, 60, 255], (len(mesh.vertices), 1))
    return mesh


@needs_gl
def test_the_renderer_agrees_flipped_view_equals_the_mirrored_mesh_seen_from_the_mirrored_pose(renderer64):
    mesh = _l_shape()
    mirrored = mesh.copy()
    M = np.eye(4)
    M[:3, :3] = OBJECT_MIRROR
    mirrored.apply_transform(M)
    T = _poses(6, seed=3)
    K = default_intrinsics(64).numpy()
    a = renderer64.render(mesh, T, K, compute_depth=False).mask
    b = renderer64.render(mirrored, mirror_pose(T), mirror_intrinsics(K, 64), compute_depth=False).mask
    flipped = a[:, :, ::-1]
    iou = (flipped & b).sum((1, 2)) / (flipped | b).sum((1, 2))
    assert iou.min() > 0.97, iou
    # and it is not the unflipped view: the object has no mirror symmetry
    iou_unflipped = (a & b).sum((1, 2)) / (a | b).sum((1, 2))
    assert iou_unflipped.mean() < iou.mean() - 0.05


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    if not _OK:
        pytest.skip(f"EGL unavailable: {_WHY[:200]}")
    out = tmp_path_factory.mktemp("mirror") / "src"
    render_dataset(out, objects_per_category={"train": 2, "novel_instances": 1}, image_size=32,
                   seed=5, workers=0, categories=["chair", "table"], splits=["train", "novel_instances"],
                   progress=False)
    return out


@needs_gl
def test_a_mirrored_dataset_is_a_valid_training_set_of_the_mirrored_objects(source, tmp_path):
    out = tmp_path / "mirror"
    assert mirror_dataset(source, out, ["train"], progress=False) == {"train": 4}
    assert check_dataset(out) == []  # check-data finds nothing wrong
    assert not (out / "novel_instances").exists()
    src, dst = read_split(source, "train"), read_split(out, "train")
    assert [r.obj_id for r in dst.records] == [f"{r.obj_id}_mirror" for r in src.records]
    for i in range(len(src)):
        for v in (0, 7):
            a = view_image_path(src.root, i, v).read_bytes()
            b = view_image_path(dst.root, i, v).read_bytes()
            assert a != b
        import cv2

        a = cv2.imread(str(view_image_path(src.root, i, 3)), cv2.IMREAD_UNCHANGED)
        b = cv2.imread(str(view_image_path(dst.root, i, 3)), cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(b, a[:, ::-1])
        pa, pb = np.load(object_dir(src.root, i) / POSES_NAME), np.load(object_dir(dst.root, i) / POSES_NAME)
        np.testing.assert_allclose(pb["ref"], mirror_pose(pa["ref"]), atol=1e-6)
        np.testing.assert_allclose(pb["query"], mirror_pose(pa["query"]), atol=1e-6)
    # the mesh is rebuilt from the record: the source's, reflected
    rec_src = json.loads((source / "train" / METADATA_NAME).read_text())[0]
    rec_dst = json.loads((out / "train" / METADATA_NAME).read_text())[0]
    v_src = np.asarray(load_record_mesh(rec_src).vertices)
    v_dst = np.asarray(load_record_mesh(rec_dst).vertices)
    np.testing.assert_allclose(v_dst, v_src @ OBJECT_MIRROR.T, atol=1e-9)
    # and the pair dataset reads it
    pairs = TrainPairDataset(dst, dst.category_names, image_size=32)
    assert len(pairs) == 4 * 90
    item = pairs[0]  # object 0, views 0 -> 1: the reader sees the mirrored poses
    pa = np.load(object_dir(src.root, 0) / POSES_NAME)
    np.testing.assert_allclose(item.R_ref.numpy(), mirror_pose(pa["ref"][0])[:3, :3], atol=1e-5)
    # an interrupted run resumes: a deleted object folder is the only one written again
    import shutil

    shutil.rmtree(object_dir(dst.root, 2))
    assert mirror_dataset(source, out, ["train"], progress=False) == {"train": 1}
    assert check_dataset(out) == []
    # a killed run: an object folder without its record, and a temporary left behind
    (object_dir(dst.root, 1) / "record.json").unlink()
    (dst.root / "images" / ".000003.tmp-99999").mkdir()
    assert mirror_dataset(source, out, ["train"], progress=False) == {"train": 1}
    assert check_dataset(out) == []


@needs_gl
def test_bad_sources_and_destinations_are_named(source, tmp_path, capsys):
    with pytest.raises(MirrorError, match="no such dataset folder"):
        mirror_dataset(tmp_path / "nothing", tmp_path / "out")
    with pytest.raises(MirrorError, match="another folder than its source"):
        mirror_dataset(source, source)
    with pytest.raises(MirrorError, match="unseen.*no such split"):
        mirror_dataset(source, tmp_path / "out", ["unseen"])
    other = tmp_path / "other"
    other.mkdir()
    (other / "render_config.json").write_text('{"seed": 99}')
    with pytest.raises(MirrorError, match="holds another dataset"):
        mirror_dataset(source, other, ["train"])
    assert cli_main(["mirror", str(tmp_path / "nothing"), str(tmp_path / "o")]) == 2
    assert "nothing: no such dataset folder" in capsys.readouterr().err


@needs_gl
def test_a_broken_source_object_is_named_and_leaves_nothing_behind(source, tmp_path):
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(source, broken)
    view_image_path(broken / "train", 1, 4).write_bytes(b"not a png")
    out = tmp_path / "out"
    with pytest.raises(MirrorError, match=r"000001/000004_ref.png: missing or not a readable image"):
        mirror_dataset(broken, out, ["train"], progress=False)
    images = out / "train" / "images"
    assert sorted(p.name for p in images.iterdir()) == ["000000"]  # no temporary, no metadata
    assert not (out / "train" / METADATA_NAME).exists()
