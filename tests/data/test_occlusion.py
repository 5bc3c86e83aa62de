"""Gaussian-noise occlusion: covered fraction of the object bbox, placement, reproducibility."""

from __future__ import annotations

import pytest
import torch

from nope_pl.data.occlusion import GaussianNoiseOcclusion, mask_bbox, occlusion_sample_ids

PAPER_RATIOS = [0.05, 0.10, 0.15, 0.20, 0.25]


def _ellipse_masks(batch_size: int, size: int, seed: int = 0) -> torch.Tensor:
    """(B, 1, size, size) filled ellipses of random centre and radii (object silhouettes)."""
    g = torch.Generator().manual_seed(seed)
    yy, xx = torch.meshgrid(torch.arange(size), torch.arange(size), indexing="ij")
    masks = []
    for _ in range(batch_size):
        cy, cx = (0.3 + 0.4 * torch.rand(2, generator=g)) * size
        ry, rx = (0.1 + 0.2 * torch.rand(2, generator=g)) * size
        masks.append((((yy - cy) / ry) ** 2 + ((xx - cx) / rx) ** 2 <= 1).float())
    return torch.stack(masks).unsqueeze(1)


def _bbox_region(mask: torch.Tensor) -> torch.Tensor:
    """(B, 1, H, W) bool: inside the inclusive bbox of each mask."""
    box, _ = mask_bbox(mask)
    H, W = mask.shape[-2:]
    ys, xs = torch.arange(H).view(1, H, 1), torch.arange(W).view(1, 1, W)
    x0, y0, x1, y1 = (box[:, i].view(-1, 1, 1) for i in range(4))
    return ((ys >= y0) & (ys <= y1) & (xs >= x0) & (xs <= x1)).unsqueeze(1)


def test_mask_bbox_is_inclusive():
    mask = torch.zeros(2, 1, 10, 12)
    mask[0, 0, 2:5, 3:9] = 1.0  # rows 2..4, cols 3..8
    box, valid = mask_bbox(mask)
    assert box[0].tolist() == [3, 2, 8, 4]
    assert valid.tolist() == [True, False]


@pytest.mark.parametrize("ratio", PAPER_RATIOS)
def test_covers_the_requested_fraction_of_the_bbox_and_only_inside_it(ratio):
    mask = _ellipse_masks(16, 128)
    image = torch.rand(16, 3, 128, 128) * mask
    out, occluder = GaussianNoiseOcclusion(ratio, seed=0)(image, mask, return_occluder=True)

    inside = _bbox_region(mask)
    bbox_area = inside.sum(dim=(1, 2, 3)).float()
    covered = occluder.sum(dim=(1, 2, 3)).float()
    target = ratio * bbox_area
    # Whole-pixel sides: the area misses the target by at most half a row of the rectangle ...
    box, _ = mask_bbox(occluder.float())
    longer_side = torch.maximum(box[:, 2] - box[:, 0], box[:, 3] - box[:, 1]) + 1
    assert ((covered - target).abs() <= 0.5 * longer_side).all()
    # ... which, for bboxes of 25 to 75 px a side, is within 10 % of the requested fraction.
    torch.testing.assert_close(
        covered / bbox_area, torch.full((16,), ratio), atol=0.1 * ratio, rtol=0
    )
    assert not (occluder & ~inside).any()  # the rectangle lies inside the bbox
    assert torch.equal(out[~occluder.expand_as(out)], image[~occluder.expand_as(image)])


def test_occluder_is_one_axis_aligned_rectangle_of_noise_in_unit_range():
    mask = _ellipse_masks(8, 96)
    image = torch.zeros(8, 3, 96, 96)
    out, occluder = GaussianNoiseOcclusion(0.25, seed=3)(image, mask, return_occluder=True)
    box, _ = mask_bbox(occluder.float())
    box_area = (box[:, 2] - box[:, 0] + 1) * (box[:, 3] - box[:, 1] + 1)
    assert torch.equal(occluder.sum(dim=(1, 2, 3)), box_area)  # filled rectangle
    fill = out[occluder.expand_as(out)]
    assert fill.min() >= 0.0 and fill.max() <= 1.0
    assert fill.mean().item() == pytest.approx(0.5, abs=0.02)  # noise_mean, clipped symmetric
    assert fill.std().item() > 0.15


def test_aspect_is_clamped_when_the_rectangle_cannot_fit():
    # A flat 6 x 100 bbox and only tall rectangles allowed: the aspect must give way.
    mask = torch.zeros(4, 1, 64, 128)
    mask[..., 30:36, 10:110] = 1.0
    occlusion = GaussianNoiseOcclusion(0.5, seed=0, aspect_range=(2.0, 4.0))
    _, occluder = occlusion(torch.rand(4, 3, 64, 128), mask, return_occluder=True)
    assert not (occluder & ~(mask > 0)).any()
    torch.testing.assert_close(
        occluder.sum(dim=(1, 2, 3)).float() / 600.0, torch.full((4,), 0.5), atol=0.01, rtol=0
    )


def test_ratio_one_covers_the_whole_bbox():
    mask = _ellipse_masks(4, 64)
    _, occluder = GaussianNoiseOcclusion(1.0, seed=0)(
        torch.rand(4, 3, 64, 64), mask, return_occluder=True
    )
    assert torch.equal(occluder, _bbox_region(mask))


def test_ratio_zero_is_the_identity_even_for_empty_masks():
    image = torch.rand(3, 3, 32, 32)
    out, occluder = GaussianNoiseOcclusion(0.0, seed=0)(
        image, torch.zeros(3, 1, 32, 32), return_occluder=True
    )
    assert torch.equal(out, image) and out is not image
    assert not occluder.any()


def test_reproducible_per_sample_id_whatever_the_batch():
    mask = _ellipse_masks(6, 64, seed=1)
    image = torch.rand(6, 3, 64, 64)
    ids = occlusion_sample_ids(torch.arange(6), torch.full((6,), 7))
    occlusion = GaussianNoiseOcclusion(0.15, seed=42)

    full = occlusion(image, mask, ids)
    torch.testing.assert_close(occlusion(image, mask, ids), full, rtol=0, atol=0)
    # Sample 4 alone, or in a shuffled batch, gets the very same occluded image.
    alone = occlusion(image[4:5], mask[4:5], ids[4:5])
    torch.testing.assert_close(alone[0], full[4], rtol=0, atol=0)
    perm = torch.tensor([5, 3, 4, 0, 2, 1])
    shuffled = occlusion(image[perm], mask[perm], ids[perm])
    torch.testing.assert_close(shuffled, full[perm], rtol=0, atol=0)
    # Another sweep seed places other rectangles.
    other = GaussianNoiseOcclusion(0.15, seed=43)(image, mask, ids)
    assert not torch.equal(other, full)


def test_without_seed_draws_from_the_global_rng():
    mask = _ellipse_masks(4, 64)
    image = torch.rand(4, 3, 64, 64)
    occlusion = GaussianNoiseOcclusion(0.2, seed=None)
    torch.manual_seed(0)
    a = occlusion(image, mask)
    torch.manual_seed(0)
    assert torch.equal(occlusion(image, mask), a)
    assert not torch.equal(occlusion(image, mask), a)


def test_empty_mask_raises_or_is_skipped_and_flagged():
    mask = _ellipse_masks(3, 32)
    mask[1] = 0.0
    image = torch.rand(3, 3, 32, 32)
    with pytest.raises(ValueError, match=r"empty object mask for batch samples \[1\]"):
        GaussianNoiseOcclusion(0.1, seed=0)(image, mask)
    out, occluder = GaussianNoiseOcclusion(0.1, seed=0, on_empty="skip")(
        image, mask, return_occluder=True
    )
    assert occluder.flatten(1).any(dim=1).tolist() == [True, False, True]
    assert torch.equal(out[1], image[1])


def test_invalid_arguments_are_rejected():
    with pytest.raises(ValueError, match="ratio"):
        GaussianNoiseOcclusion(1.5)
    with pytest.raises(ValueError, match="aspect_range"):
        GaussianNoiseOcclusion(0.1, aspect_range=(2.0, 1.0))
    with pytest.raises(ValueError, match="sample_ids"):
        GaussianNoiseOcclusion(0.1)(torch.rand(2, 3, 8, 8), torch.ones(2, 1, 8, 8), torch.arange(3))


def test_sample_ids_identify_query_images():
    ids = occlusion_sample_ids(torch.tensor([0, 0, 3]), torch.tensor([5, 9, 5]))
    assert ids.tolist() == [5, 9, 3005]
