"""Image preparation: where the object is, how it is cropped, and what bad inputs say."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from nope_pl.inference import (
    DEFAULT_MARGIN,
    InputError,
    bbox_from_mask,
    load_image,
    parse_bbox,
    prepare_image,
    square_crop_box,
)


def rgba_square(H=60, W=80, box=(30, 10, 50, 40), colour=(200, 100, 50)):
    """An RGBA image, transparent except an opaque coloured rectangle ``box`` (xyxy)."""
    image = np.zeros((H, W, 4), np.uint8)
    x0, y0, x1, y1 = box
    image[y0:y1, x0:x1] = (*colour, 255)
    return image


def write_png(path, array):
    """Write RGB(A) (H, W, C) arrays as PNG (OpenCV stores BGR(A))."""
    code = cv2.COLOR_RGBA2BGRA if array.ndim == 3 and array.shape[2] == 4 else cv2.COLOR_RGB2BGR
    cv2.imwrite(str(path), cv2.cvtColor(array, code) if array.ndim == 3 else array)
    return path


def test_square_crop_is_centred_on_the_box_with_the_margin():
    # box 20 wide, 30 tall: side = 30 * (1 + 2 * 0.5) = 60, centred on (40, 25)
    assert square_crop_box((30, 10, 50, 40), margin=0.5) == (10, -5, 70, 55)
    assert square_crop_box((0, 0, 10, 10), margin=0.0) == (0, 0, 10, 10)


def test_bbox_from_mask_is_tight_and_max_exclusive():
    mask = np.zeros((10, 12), bool)
    mask[2:5, 3:9] = True
    assert bbox_from_mask(mask) == (3, 2, 9, 5)
    assert bbox_from_mask(np.zeros((4, 4), bool)) is None


def test_rgba_object_fills_the_crop_as_the_margin_says():
    prepared = prepare_image(rgba_square(), image_size=32, margin=0.25)
    assert prepared.image.shape == (3, 32, 32) and prepared.mask.shape == (1, 32, 32)
    assert prepared.bbox == (30, 10, 50, 40)
    # the box's longer side (30 px, vertical) spans 1 / (1 + 2 * 0.25) of the crop
    rows = prepared.mask[0].any(dim=1).nonzero()
    assert (rows.max() - rows.min() + 1) / 32 == pytest.approx(1 / 1.5, abs=1 / 32)
    # colours are kept inside the object, the rest is black (composited over black)
    inside = prepared.image[:, 16, 16]
    torch.testing.assert_close(inside, torch.tensor([200, 100, 50]) / 255.0, atol=1e-3, rtol=0)
    assert prepared.image[:, 0, 0].abs().max() == 0


def test_padding_is_black_where_the_square_leaves_the_image():
    image = np.full((40, 40, 3), 255, np.uint8)  # a white image, object in the top-left corner
    prepared = prepare_image(image, 20, bbox=(0, 0, 10, 10), margin=0.5)
    assert prepared.crop_box == (-5, -5, 15, 15)
    assert prepared.image[:, :4, :4].abs().max() == 0  # outside the image: padding
    assert prepared.image[:, 10, 10].min() > 0.99  # inside the box: the image


def test_no_margin_keeps_the_whole_image_padded_to_a_square():
    prepared = prepare_image(rgba_square(60, 80), 40, margin=None)
    assert prepared.crop_box == (0, -10, 80, 70)
    assert prepared.mask.sum() == pytest.approx(20 * 30 / 4, rel=0.1)  # scale 40 / 80


def test_mask_precedence_mask_then_alpha_then_bbox_then_non_black():
    rgba = rgba_square()
    mask = np.zeros(rgba.shape[:2], bool)
    mask[20:30, 35:45] = True
    assert prepare_image(rgba, 16, mask=mask).bbox == (35, 20, 45, 30)  # explicit mask wins
    assert prepare_image(rgba, 16).bbox == (30, 10, 50, 40)  # alpha
    rgb = np.full((60, 80, 3), 90, np.uint8)
    boxed = prepare_image(rgb, 16, bbox="10,10,30,20", margin=0.0)  # the box is the mask
    assert boxed.bbox == (10, 10, 30, 20) and boxed.mask.mean() == pytest.approx(0.5, abs=0.07)
    on_black = prepare_image(rgba[..., :3], 16)  # render on black, no alpha: non-black pixels
    assert on_black.bbox == (30, 10, 50, 40)


def test_default_margin_matches_the_dataset_framing():
    # the longer side of the object box spans ~78% of the crop, like a median dataset render
    assert 1 / (1 + 2 * DEFAULT_MARGIN) == pytest.approx(0.78, abs=0.01)


def test_resized_to_the_model_size_from_any_source_size(tmp_path):
    for size in (16, 64, 100):
        prepared = prepare_image(rgba_square(240, 320, (100, 40, 200, 160)), size)
        assert prepared.image.shape == (3, size, size)
        assert 0.0 <= float(prepared.image.min()) and float(prepared.image.max()) <= 1.0


def test_files_rgba_mask_and_bbox(tmp_path):
    rgba = rgba_square()
    write_png(tmp_path / "obj.png", rgba)
    write_png(tmp_path / "obj_rgb.png", np.ascontiguousarray(rgba[..., :3]))
    write_png(tmp_path / "mask.png", (rgba[..., 3] > 0).astype(np.uint8) * 255)
    from_rgba = load_image(tmp_path / "obj.png", 32)
    from_mask = load_image(tmp_path / "obj_rgb.png", 32, mask_path=tmp_path / "mask.png")
    torch.testing.assert_close(from_rgba.image, from_mask.image)
    from_box = load_image(tmp_path / "obj_rgb.png", 32, bbox=(30, 10, 50, 40))
    torch.testing.assert_close(from_rgba.image, from_box.image)
    assert from_rgba.source == str(tmp_path / "obj.png")


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("missing", r"--ref .*nope\.png: file not found"),
        ("not_an_image", r"--ref .*junk\.png: not a readable image"),
        ("empty_mask", r"--ref-mask .*empty\.png.*mask is empty"),
        ("mask_size", r"--ref-mask .*small\.png: mask size 10x10 does not match .* 80x60"),
        ("bbox_outside", r"--ref-bbox \(70, 10, 90, 40\): outside the image"),
        ("bbox_text", r"--ref-bbox '1,2,3': expected four numbers"),
        ("bbox_empty", r"--ref-bbox '5,5,5,9': empty box"),
        ("transparent", r"alpha channel\): the object mask is empty"),
    ],
)
def test_bad_inputs_name_the_file_and_argument(tmp_path, case, expected):
    rgb = np.full((60, 80, 3), 120, np.uint8)
    write_png(tmp_path / "img.png", rgb)
    path, kwargs = tmp_path / "img.png", {}
    if case == "missing":
        path = tmp_path / "nope.png"
    elif case == "not_an_image":
        path = tmp_path / "junk.png"
        path.write_text("not a png")
    elif case == "empty_mask":
        kwargs["mask_path"] = write_png(tmp_path / "empty.png", np.zeros((60, 80), np.uint8))
    elif case == "mask_size":
        kwargs["mask_path"] = write_png(tmp_path / "small.png", np.full((10, 10), 255, np.uint8))
    elif case == "bbox_outside":
        kwargs["bbox"] = "70,10,90,40"
    elif case == "bbox_text":
        kwargs["bbox"] = "1,2,3"
    elif case == "bbox_empty":
        kwargs["bbox"] = "5,5,5,9"
    elif case == "transparent":
        path = write_png(tmp_path / "clear.png", np.zeros((60, 80, 4), np.uint8))
    with pytest.raises(InputError, match=expected):
        load_image(path, 16, name="--ref", **kwargs)


def test_parse_bbox_accepts_sequences_and_rounds():
    assert parse_bbox([1.4, 2.6, 10, 20]) == (1, 3, 10, 20)
    assert parse_bbox(" 1, 2, 3, 4 ") == (1, 2, 3, 4)
