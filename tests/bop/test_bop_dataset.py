"""The BOP reader on a hand-written two-object scene: poses, intrinsics, boxes, masks and depth
in BOP units; targets files; clear errors naming the file."""

import json

import cv2
import numpy as np
import pytest

from nope_pl.bop.dataset import BopDataset, BopFormatError


def _write_bop(root):
    (root / "models").mkdir(parents=True)
    (root / "models" / "models_info.json").write_text(json.dumps({
        "1": {"diameter": 100.0, "symmetries_continuous": [{"axis": [0, 0, 1], "offset": [0, 0, 0]}]},
        "2": {"diameter": 80.0},
    }))
    scene = root / "test" / "000003"
    for sub in ("rgb", "depth", "mask_visib"):
        (scene / sub).mkdir(parents=True)
    R = np.eye(3).ravel().tolist()
    (scene / "scene_gt.json").write_text(json.dumps({"7": [
        {"cam_R_m2c": R, "cam_t_m2c": [10, 20, 900], "obj_id": 1},
        {"cam_R_m2c": R, "cam_t_m2c": [-50, 0, 1000], "obj_id": 2},
    ]}))
    (scene / "scene_gt_info.json").write_text(json.dumps({"7": [
        {"bbox_visib": [5, 6, 20, 10], "visib_fract": 0.9},
        {"bbox_visib": [30, 2, 8, 8], "visib_fract": 0.05},
    ]}))
    (scene / "scene_camera.json").write_text(json.dumps({"7": {"cam_K": [500, 0, 32, 0, 500, 24, 0, 0, 1],
                                                              "depth_scale": 0.1}}))
    cv2.imwrite(str(scene / "rgb" / "000007.png"), np.zeros((48, 64, 3), np.uint8))
    cv2.imwrite(str(scene / "depth" / "000007.png"), np.full((48, 64), 9000, np.uint16))
    cv2.imwrite(str(scene / "mask_visib" / "000007_000000.png"), np.zeros((48, 64), np.uint8))
    return root


def test_targets_poses_and_units(tmp_path):
    ds = BopDataset(_write_bop(tmp_path / "bop"), "test")
    targets, skipped = ds.targets(min_visib_fract=0.1)
    assert [(t.obj_id, t.gt_index) for t in targets] == [(1, 0)]
    assert [(t.obj_id, t.visib_fract) for t in skipped] == [(2, 0.05)]  # reported, not dropped
    t = targets[0]
    assert t.scene_id == 3 and t.im_id == 7 and np.allclose(t.t, [10, 20, 900])
    assert t.K[0, 0] == 500 and t.K[1, 2] == 24 and t.bbox_xyxy == (5, 6, 25, 16)
    assert t.mask_visib_path.name == "000007_000000.png"
    assert ds.depth_mm(t)[0, 0] == pytest.approx(900.0)  # 9000 x depth_scale 0.1
    assert len(ds.symmetries(1)) > 300 and len(ds.symmetries(2)) == 1


def test_a_targets_file_selects_and_checks_counts(tmp_path):
    root = _write_bop(tmp_path / "bop")
    ds = BopDataset(root, "test")
    (root / "targets.json").write_text(json.dumps([{"scene_id": 3, "im_id": 7, "obj_id": 2, "inst_count": 1}]))
    targets, _ = ds.targets(root / "targets.json")
    assert [t.obj_id for t in targets] == [2]
    (root / "bad.json").write_text(json.dumps([{"scene_id": 3, "im_id": 7, "obj_id": 2, "inst_count": 2}]))
    with pytest.raises(BopFormatError, match="asks for 2 instance"):
        ds.targets(root / "bad.json")


def test_format_errors_name_the_file(tmp_path):
    root = _write_bop(tmp_path / "bop")
    with pytest.raises(BopFormatError, match="--split val: no folder"):
        BopDataset(root, "val")
    (root / "test" / "000003" / "scene_camera.json").write_text("{not json")
    with pytest.raises(BopFormatError, match="scene_camera.json: not valid JSON"):
        BopDataset(root, "test").targets()
    (root / "models" / "models_info.json").unlink()
    with pytest.raises(BopFormatError, match="models_info.json: missing"):
        BopDataset(root, "test")
