"""`python -m nope_pl bop eval` on a tiny synthetic BOP set, and the pieces it is made of.

The pose errors are checked on the ground-truth pose (zero everywhere) and on a known shift
(MSSD = the shift); the camera turned onto the box centre and the translation from a box are
checked against hand-computed cases; the command writes the BOP results CSVs and the tables.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from nope_pl.bop.dataset import BopDataset
from nope_pl.bop.evaluate import (
    BopEvalOptions,
    _Objects,
    pose_errors,
    ray_alignment,
    translation_from_box,
)
from nope_pl.bop.scenes import BopSceneSpec

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")
SPEC = BopSceneSpec(scenes=1, images_per_scene=1, objects_per_scene=3, image_size=96, seed=5,
                    categories=["bottle", "mug", "clock", "bus"])


@pytest.fixture(scope="module")
def bop_dir(write_bop):
    return write_bop("tiny", SPEC)


def test_ray_alignment_turns_the_optical_axis_onto_the_pixel_ray():
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    np.testing.assert_allclose(ray_alignment(K, (320, 240)), np.eye(3), atol=1e-12)
    R = ray_alignment(K, (420, 140))
    d = np.array([100 / 500, -100 / 500, 1.0])
    np.testing.assert_allclose(R @ [0, 0, 1], d / np.linalg.norm(d), atol=1e-12)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)


def test_translation_from_the_box_of_a_sphere_is_exact():
    K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    t = np.array([50.0, -20.0, 1000.0])  # a sphere of diameter 100 mm there
    u, v = (K @ t)[:2] / t[2]
    side = 600.0 * 100.0 / 1000.0  # its image: a disc of this diameter (small-angle)
    box = (u - side / 2, v - side / 2, side, side)
    np.testing.assert_allclose(translation_from_box(K, box, 100.0), t, rtol=1e-9)


def test_errors_of_the_true_pose_are_zero_and_a_shift_gives_its_mssd(bop_dir):
    from nope_pl.render.renderer import Renderer

    ds = BopDataset(bop_dir, "test")
    target = ds.targets(bop_dir / "test_targets_bop19.json")[0][0]
    obj = _Objects(ds, BopEvalOptions()).get(target.obj_id)
    with Renderer(SPEC.image_size, supersample=1, near=10.0, far=100_000.0) as renderer:
        depth = ds.depth_mm(target)
        exact = pose_errors(target.R, target.t, target, obj, renderer, depth)
        assert exact["rot_err_deg"] == pytest.approx(0.0, abs=1e-4)
        assert exact["mssd_mm"] == pytest.approx(0.0, abs=1e-6) and exact["mspd_px"] == pytest.approx(0.0, abs=1e-6)
        assert exact["vsd"] == pytest.approx(0.0, abs=1e-9)
        shifted = pose_errors(target.R, target.t + [10.0, 0, 0], target, obj, renderer, depth)
        assert shifted["mssd_mm"] == pytest.approx(10.0, rel=1e-9) and shifted["t_err_mm"] == pytest.approx(10.0)
        flipped = pose_errors(target.R @ np.diag([-1.0, -1.0, 1.0]), target.t, target, obj, renderer, depth)
        z_sym = ds.models_info[target.obj_id].get("symmetries_continuous")
        assert (flipped["rot_err_deg"] < 1.0) == bool(z_sym)  # 180 deg about z: 0 for a bottle
        assert flipped["vsd"] > 0.0 or z_sym


def test_the_command_writes_bop_csvs_and_tables(bop_dir, tiny_ckpt, tmp_path):
    from nope_pl.cli import main

    out = tmp_path / "eval"
    assert main(["bop", "eval", "--dataset", str(bop_dir), "--out", str(out), "--ckpt", str(tiny_ckpt),
                 "--template-level", "0", "--no-progress"]) == 0
    summary = json.loads((out / "results.json").read_text())
    n = summary["targets"]
    targets = json.loads((bop_dir / "test_targets_bop19.json").read_text())
    assert n == len(targets) >= 1
    for mode in ("nope", "cad", "prior"):
        for t_name in ("gt", "box"):
            entry = summary["table"][f"{mode}/t_{t_name}"]
            assert all(0.0 <= v <= 100.0 for v in entry["mean"].values())
            with (out / f"{mode}-t{t_name}_tiny-test.csv").open() as f:
                rows = list(csv.DictReader(f))
            assert list(rows[0]) == ["scene_id", "im_id", "obj_id", "score", "R", "t", "time"] and len(rows) == n
            R = np.array([float(x) for x in rows[0]["R"].split()]).reshape(3, 3)
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-6)
        # ground-truth translation rows carry the true t; the box rows do not
        assert summary["table"][f"{mode}/t_gt"]["pooled"]["t_err_median_mm"] == pytest.approx(0.0, abs=1e-3)
    md = (out / "results.md").read_text()
    assert "VSD recall" in md and "| prior | from the box |" in md
    assert summary["options"]["two_way"] == 40  # ranked as pose ranks, and said so


def test_bad_arguments_name_themselves(bop_dir, tmp_path, capsys):
    from nope_pl.cli import main

    assert main(["bop", "eval", "--dataset", str(bop_dir), "--out", str(tmp_path), "--modes", "nope,magic"]) == 2
    assert "magic" in capsys.readouterr().err
    assert main(["bop", "eval", "--dataset", str(bop_dir), "--out", str(tmp_path), "--obj-ids", "x-3"]) == 2
    assert "--obj-ids" in capsys.readouterr().err
    assert main(["bop", "eval", "--dataset", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2
    assert main(["bop", "eval", "--dataset", str(bop_dir), "--out", str(tmp_path), "--two-way", "-1"]) == 2
    assert "--two-way -1" in capsys.readouterr().err


def test_detections_replace_the_true_boxes_and_a_missing_one_is_a_miss(bop_dir, tiny_ckpt, tmp_path):
    from nope_pl.bop.evaluate import evaluate_bop

    ds = BopDataset(bop_dir, "test")
    targets, _ = ds.targets(bop_dir / "test_targets_bop19.json")
    detections = [{"scene_id": t.scene_id, "image_id": t.im_id, "category_id": t.obj_id,
                   "bbox": [t.bbox_visib[0] + 1, t.bbox_visib[1], t.bbox_visib[2], t.bbox_visib[3]], "score": 0.9}
                  for t in targets[1:]]  # the first instance is not detected
    path = tmp_path / "dets.json"
    path.write_text(json.dumps(detections))
    summary = evaluate_bop(ds, tmp_path / "out", BopEvalOptions(ckpt=str(tiny_ckpt), template_level=0,
                                                               modes=("prior",), detections=str(path)),
                           bop_dir / "test_targets_bop19.json", progress=False)
    assert summary["missed_detections"] == 1 and summary["targets"] == len(targets)
    pooled = summary["table"]["prior/t_gt"]["pooled"]
    assert pooled["n"] == len(targets)  # the miss is counted, as wrong
    with (tmp_path / "out" / "prior-tgt_tiny-test.csv").open() as f:
        assert len(list(csv.DictReader(f))) == len(targets) - 1  # no estimate written for it
    path.write_text(json.dumps([{"scene_id": 0, "image_id": 0, "category_id": 1, "bbox": [1, 2, 0, 5]}]))
    from nope_pl.bop.dataset import BopFormatError

    with pytest.raises(BopFormatError, match="detection 0"):
        evaluate_bop(ds, tmp_path / "o2", BopEvalOptions(ckpt=str(tiny_ckpt), modes=("prior",), detections=str(path)),
                     progress=False)
