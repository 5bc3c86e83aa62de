"""`check-data` reports every problem of a dataset at once; fit/test/pose stop on the same ones.

One fake dataset is damaged in every way the checker knows, each in a different file, and
every damage must appear in one run, named by its file.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from fake_data import write_fake_dataset, write_tiny_autoencoder

from nope_pl.cli import main
from nope_pl.data.dataset import DatasetError, read_split
from nope_pl.data.validate import check_dataset

CONFIG = Path(__file__).parents[2] / "configs" / "quickstart.yaml"


def _folder(root: Path, split: str, idx: int) -> Path:
    return root / split / "images" / f"{idx:06d}"


def _set_pose(root: Path, split: str, idx: int, view: int, value) -> Path:
    path = _folder(root, split, idx) / "poses.npz"
    with np.load(path) as npz:
        arrays = dict(npz)
    arrays["ref"][view] = value(arrays["ref"][view])
    np.savez(path, **arrays)
    return path


def _nan(T):
    T = T.copy()
    T[0, 3] = np.nan
    return T


def _reflect(T):
    T = T.copy()
    T[:3, 0] *= -1
    return T


def _damage(root: Path) -> dict[str, tuple[Path, str]]:
    """Damage the dataset; expected (file, message fragment) per kind."""
    expected = {}
    expected["nan_pose"] = (_set_pose(root, "train", 0, 1, _nan), "ref[1] (T_cam_obj) has non-finite")
    expected["reflection"] = (_set_pose(root, "train", 1, 2, _reflect), "ref[2] (T_cam_obj) the 3x3 block is not a rotation")
    missing = _folder(root, "train", 2) / "000003_query.png"
    missing.unlink()
    expected["missing_view"] = (missing, "missing view image")
    truncated = _folder(root, "novel_instances", 0) / "000000_ref.png"
    truncated.write_bytes(truncated.read_bytes()[:-30])
    expected["truncated"] = (truncated, "not a decodable image")
    grey = _folder(root, "novel_instances", 1) / "000001_ref.png"
    from PIL import Image

    Image.fromarray(np.full((16, 16), 128, np.uint8), mode="L").save(grey)
    expected["mode"] = (grey, "mode L")
    empty = _folder(root, "unseen", 0) / "000001_query.png"
    cv2.imwrite(str(empty), np.zeros((16, 16, 4), np.uint8))
    expected["empty_mask"] = (empty, "empty object mask")
    full = _folder(root, "unseen", 0) / "000002_query.png"
    cv2.imwrite(str(full), np.full((16, 16, 4), 200, np.uint8))
    expected["full_mask"] = (full, "full object mask")
    cut = _folder(root, "unseen", 1) / "000000_ref.png"
    img = np.zeros((16, 16, 4), np.uint8)
    cv2.circle(img, (1, 8), 4, (90, 90, 90, 255), -1)
    cv2.imwrite(str(cut), img)
    expected["cut"] = (cut, "object cut by the image border")
    extra = _folder(root, "train", 3) / "notes.txt"
    extra.write_text("hello")
    expected["extra"] = (extra, "unexpected file")
    leftover = _folder(root, "train", 3) / ".000000_ref.tmp-123.png"
    leftover.write_bytes(b"x")
    expected["leftover"] = (leftover, "left-over temporary file")
    meta = root / "unseen" / "metaData_shapeNet.json"
    entries = json.loads(meta.read_text())
    entries.append(dict(entries[0], obj_id="ghost"))
    meta.write_text(json.dumps(entries))
    expected["record_without_images"] = (_folder(root, "unseen", 2), "missing: the images of record 2")
    orphan = _folder(root, "novel_instances", 7)
    orphan.mkdir()
    expected["images_without_record"] = (orphan, "image folder without a metadata record")
    cache = root / ".latents" / "train-0123456789abcdef.pt"
    cache.parent.mkdir()
    torch.save(torch.zeros(3, 10, 4, 4, 4), cache)
    expected["stale_cache"] = (cache, "does not match the split (4 objects")
    return expected


def test_a_clean_dataset_passes(fake_dataset, capsys):
    assert check_dataset(fake_dataset) == []
    assert main(["check-data", str(fake_dataset)]) == 0
    assert "no problem found" in capsys.readouterr().out


def test_every_problem_is_reported_at_once(fake_dataset, capsys):
    expected = _damage(fake_dataset)
    problems = check_dataset(fake_dataset)
    for kind, (path, fragment) in expected.items():
        hits = [p for p in problems if p.path == path and fragment in p.message]
        assert hits, f"{kind}: {path}: {fragment!r} not in {[str(p) for p in problems]}"
    assert main(["check-data", str(fake_dataset)]) == 1
    out = capsys.readouterr()
    assert len(out.out.strip().splitlines()) == len(problems)
    assert f"{len(problems)} problem(s)" in out.err
    # --quick skips the pixels but still finds poses, missing and extra files
    quick = check_dataset(fake_dataset, deep=False)
    assert any("non-finite" in p.message for p in quick)
    assert not any("decodable" in p.message for p in quick)


def test_reader_refuses_non_finite_and_non_rotation_poses(fake_dataset):
    _set_pose(fake_dataset, "unseen", 0, 0, _nan)
    with pytest.raises(DatasetError, match=r"poses.npz: ref\[0\] \(T_cam_obj\) has non-finite"):
        read_split(fake_dataset, "unseen")
    _set_pose(fake_dataset, "unseen", 0, 0, lambda T: np.eye(4))
    _set_pose(fake_dataset, "unseen", 1, 3, _reflect)
    with pytest.raises(DatasetError, match="not a rotation"):
        read_split(fake_dataset, "unseen")


def _tiny_cli(fake_dataset: Path, tmp_path: Path) -> list[str]:
    return ["--config", str(CONFIG), f"--data.init_args.root={fake_dataset}",
            "--data.init_args.render=null", "--data.init_args.image_size=32",
            f"--model.init_args.encoder={write_tiny_autoencoder(tmp_path / 'ae')}",
            "--model.init_args.unet.base_channels=8", "--model.init_args.unet.pose_embed_dim=16",
            f"--trainer.default_root_dir={tmp_path / 'run'}",
            "--trainer.logger=lightning.pytorch.loggers.CSVLogger",
            f"--trainer.logger.init_args.save_dir={tmp_path / 'logs'}",
            "--trainer.max_steps=1", "--trainer.limit_val_batches=0"]


def _error_line(capsys) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error: ")]
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


def test_fit_stops_on_a_bad_pose_with_one_line(fake_dataset, tmp_path, capsys):
    path = _set_pose(fake_dataset, "train", 0, 1, _nan)
    assert main(["fit", *_tiny_cli(fake_dataset, tmp_path)]) == 2
    err = _error_line(capsys)
    assert str(path) in err and "non-finite" in err and "check-data" in err


def test_test_stops_on_a_missing_view_with_one_line(fake_dataset, tmp_path, capsys):
    missing = _folder(fake_dataset, "unseen", 1) / "000002_query.png"
    missing.unlink()
    assert main(["test", *_tiny_cli(fake_dataset, tmp_path)]) == 2
    err = _error_line(capsys)
    assert str(missing) in err and "missing view image" in err


def test_pose_record_with_a_nan_pose_is_an_error(fake_dataset, tiny_ckpt, tmp_path, capsys):
    _set_pose(fake_dataset, "unseen", 0, 0, _nan)
    view = str(_folder(fake_dataset, "unseen", 0) / "000000_ref.png")
    rc = main(["pose", "--ckpt", str(tiny_ckpt), "--ref", view, "--query", view,
               "--record", f"{fake_dataset / 'unseen'}:0", "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "non-finite" in _error_line(capsys)
    assert not (tmp_path / "o" / "pose.json").exists()


def test_bad_trainer_values_are_one_line(fake_dataset, tmp_path, capsys):
    rc = main(["fit", *_tiny_cli(fake_dataset, tmp_path), "--trainer.max_steps=-5"])
    assert rc != 0
    assert "max_steps" in _error_line(capsys)


def test_debug_shows_the_traceback(fake_dataset, tmp_path):
    _set_pose(fake_dataset, "train", 0, 1, _nan)
    with pytest.raises(DatasetError):
        main(["fit", *_tiny_cli(fake_dataset, tmp_path), "--debug"])


def test_no_spurious_lightning_cli_warning(fake_dataset, tmp_path, recwarn, monkeypatch):
    monkeypatch.setattr("sys.argv", ["python", "fit", "--config", "x"])  # as under python -m
    assert main(["fit", *_tiny_cli(fake_dataset, tmp_path)]) == 0
    assert not [w for w in recwarn if "args parameter is intended" in str(w.message)]


def test_write_fake_dataset_is_clean(tmp_path):
    assert check_dataset(write_fake_dataset(tmp_path / "again")) == []
