"""Masks and boxes as users have them: RGBA masks with an opaque alpha, negative box values,
masks that cover everything, tiny objects and images."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from nope_pl.cli import main
from nope_pl.inference import InputError, load_image, read_mask
from nope_pl.inference.images import InputWarning


def _photo(tmp_path, size=64, box=(20, 24, 44, 40)):
    """A grey photo with a background texture and a red object in ``box``; its masks."""
    rng = np.random.default_rng(0)
    img = rng.integers(40, 200, (size, size, 3), dtype=np.uint8)
    x0, y0, x1, y1 = box
    img[y0:y1, x0:x1] = (0, 0, 255)
    path = tmp_path / "photo.png"
    cv2.imwrite(str(path), img)
    obj = np.zeros((size, size), np.uint8)
    obj[y0:y1, x0:x1] = 255
    return path, obj


def test_rgba_mask_with_opaque_alpha_is_read_by_its_colour(tmp_path):
    path, obj = _photo(tmp_path)
    mask_path = tmp_path / "mask_rgba.png"
    cv2.imwrite(str(mask_path), np.dstack([obj, obj, obj, np.full_like(obj, 255)]))
    mask = read_mask(mask_path)
    assert mask.sum() == (obj > 0).sum()  # not "everything is object"
    prepared = load_image(path, 32, mask_path=mask_path)
    assert prepared.bbox == (20, 24, 44, 40) and prepared.warnings == []


def test_rgba_mask_with_a_real_alpha_uses_the_alpha(tmp_path):
    _, obj = _photo(tmp_path)
    mask_path = tmp_path / "mask_alpha.png"
    cv2.imwrite(str(mask_path), np.dstack([np.full_like(obj, 255)] * 3 + [obj]))
    assert read_mask(mask_path).sum() == (obj > 0).sum()


def test_a_mask_covering_everything_warns(tmp_path):
    path, obj = _photo(tmp_path)
    with pytest.warns(InputWarning, match="covers 100% of the image"):
        prepared = load_image(path, 32)  # an RGB photo, no mask: every non-black pixel
    assert prepared.warnings and "--*-mask" in prepared.warnings[0]


def test_small_objects_warn_and_tiny_ones_are_errors(tmp_path):
    path, _ = _photo(tmp_path, box=(30, 30, 40, 40))
    with pytest.warns(InputWarning, match="only 10x10 pixels"):
        load_image(path, 32, bbox="30,30,40,40")
    with pytest.raises(InputError, match="at least 4 pixels a side"):
        load_image(path, 32, bbox="30,30,32,33")


def test_tiny_images_are_errors(tmp_path):
    one = tmp_path / "one.png"
    cv2.imwrite(str(one), np.full((1, 1, 4), 255, np.uint8))
    with pytest.raises(InputError, match="1x1 pixels; at least 8x8"):
        load_image(one, 32)


def test_pose_json_lists_the_warnings(tiny_ckpt, tmp_path):
    path, obj = _photo(tmp_path)
    out = tmp_path / "out"
    assert main(["pose", "--ckpt", str(tiny_ckpt), "--ref", str(path), "--query", str(path),
                 "--out", str(out), "--no-figure", "--level", "0"]) == 0
    inputs = json.loads((out / "pose.json").read_text())["inputs"]
    assert any("covers" in w for w in inputs["ref"]["warnings"])


def test_negative_box_values_need_no_equals_sign(tiny_ckpt, tmp_path, capsys):
    path, _ = _photo(tmp_path)
    rc = main(["pose", "--ckpt", str(tiny_ckpt), "--ref", str(path), "--query", str(path),
               "--query-bbox", "-5,0,70,64", "--out", str(tmp_path / "o"), "--no-figure"])
    err = capsys.readouterr().err
    assert rc == 2 and "usage:" not in err  # parsed; the box check answers, naming the flag
    assert "--query-bbox (-5, 0, 70, 64): outside the image" in err
    rc = main(["pose", "--ckpt", str(tiny_ckpt), "--ref", str(path), "--query", str(path),
               "--query-bbox", "20,24,44,40", "--ref-elevation-deg", "-10",
               "--out", str(tmp_path / "o2"), "--no-figure", "--level", "0"])
    assert rc == 0
