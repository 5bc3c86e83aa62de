"""Pins PoseErrorMetric: per-sample accumulation -> per-category median and accuracy, top-k.

Median = mean of the two middle values (numpy.median) of ALL samples seen, not a mean of
per-batch medians; accuracy = percent of errors <= threshold (inclusive); empty categories
are NaN with count 0, skipped by the mean over categories and by ``to_flat_dict``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from nope_pl.metrics import ErrorStats, PoseErrorMetric, PoseErrorResult

CATEGORIES = ["bottle", "mug", "train"]


def _data(n: int, K: int = 5, seed: int = 0, n_categories: int = 2):
    g = torch.Generator().manual_seed(seed)
    errors = torch.rand(n, K, generator=g) * 90  # (n, K) degrees
    category = torch.randint(0, n_categories, (n,), generator=g)
    return errors, category


def _numpy_reference(errors: np.ndarray, category: np.ndarray, k: int, c: int, thr: float):
    best = errors[:, :k].min(axis=1)[category == c]
    return np.median(best), 100.0 * np.mean(best <= thr)


def test_matches_a_numpy_reference_per_category_and_topk():
    errors, category = _data(41, seed=1, n_categories=3)
    metric = PoseErrorMetric(CATEGORIES, topk=(1, 3, 5), thresholds_deg=(15, 30))
    metric.update(errors, category)
    result = metric.compute()
    assert isinstance(result, PoseErrorResult)
    e, c = errors.numpy(), category.numpy()
    for k in (1, 3, 5):
        for ci, name in enumerate(CATEGORIES):
            stats = result.per_category[name][k]
            assert stats.count == int((c == ci).sum())
            for thr in (15.0, 30.0):
                median, acc = _numpy_reference(e, c, k, ci, thr)
                assert stats.median_deg == pytest.approx(median, rel=1e-6)
                assert stats.acc_pct[thr] == pytest.approx(acc, abs=1e-9)
        best_all = e[:, :k].min(axis=1)
        assert result.overall[k].median_deg == pytest.approx(np.median(best_all), rel=1e-6)
        assert result.overall[k].count == 41
        mean_median = np.mean([result.per_category[n][k].median_deg for n in CATEGORIES])
        assert result.category_mean[k].median_deg == pytest.approx(mean_median)


def test_median_is_over_all_samples_not_a_mean_of_batch_medians():
    """Two batches with medians 1 and 100: the mean of batch medians would be 50.5."""
    metric = PoseErrorMetric(["a"], topk=(1,))
    metric.update(torch.tensor([0.0, 1.0, 2.0]), torch.zeros(3, dtype=torch.long))
    metric.update(torch.tensor([100.0]), torch.zeros(1, dtype=torch.long))
    assert metric.compute().overall[1].median_deg == 1.5  # median of {0, 1, 2, 100}


def test_accuracy_threshold_is_inclusive():
    metric = PoseErrorMetric(["a"], topk=(1,), thresholds_deg=(30,))
    metric.update(torch.tensor([[30.0], [30.5]]), torch.zeros(2, dtype=torch.long))
    assert metric.compute().overall[1].acc_pct[30.0] == 50.0


def test_best_of_k_improves_with_k():
    """Top-k is the best of the first k ranked candidates, so it can only get better."""
    errors, category = _data(50, seed=2)
    metric = PoseErrorMetric(CATEGORIES[:2], topk=(1, 3, 5))
    metric.update(errors, category)
    overall = metric.compute().overall
    assert overall[1].median_deg >= overall[3].median_deg >= overall[5].median_deg
    assert overall[1].acc_pct[30.0] <= overall[3].acc_pct[30.0] <= overall[5].acc_pct[30.0]


def test_empty_category_is_nan_and_left_out():
    """No "train" samples: NaN stats with count 0; not in the mean, not in the flat dict."""
    metric = PoseErrorMetric(CATEGORIES, topk=(1,))
    metric.update(torch.tensor([10.0, 20.0, 40.0]), torch.tensor([0, 1, 1]))
    result = metric.compute()
    train = result.per_category["train"][1]
    assert train.count == 0 and math.isnan(train.median_deg)
    assert all(math.isnan(v) for v in train.acc_pct.values())
    assert result.category_mean[1].median_deg == pytest.approx((10.0 + 30.0) / 2)
    assert result.category_mean[1].acc_pct[30.0] == pytest.approx((100.0 + 50.0) / 2)
    flat = result.to_flat_dict()
    assert not any(key.startswith("train/") for key in flat)
    assert math.isnan(result.to_flat_dict(include_empty=True)["train/top1/median"])


def test_flat_dict_keys_for_logging():
    metric = PoseErrorMetric(["bottle", "mug"], topk=(1, 3), thresholds_deg=(15, 22.5))
    metric.update(torch.tensor([[5.0, 1.0, 3.0], [50.0, 20.0, 2.0]]), torch.tensor([0, 1]))
    flat = metric.compute().to_flat_dict(prefix="test/")
    assert flat["test/bottle/top1/median"] == 5.0
    assert flat["test/bottle/top1/acc15"] == 100.0
    assert flat["test/mug/top3/acc22.5"] == 100.0
    assert flat["test/mug/top1/acc22.5"] == 0.0
    assert flat["test/overall/top3/median"] == 1.5
    assert flat["test/mean/top1/median"] == 27.5
    groups = {key.split("/")[1] for key in flat}
    assert groups == {"bottle", "mug", "overall", "mean"}
    assert len(flat) == 4 * (2 * 3 + 1)  # groups x (top-k x (median + 2 accuracies) + top-1 flips)


def test_topk_larger_than_candidates_raises():
    metric = PoseErrorMetric(CATEGORIES, topk=(1, 3, 5))
    with pytest.raises(ValueError, match="top-5 requested but only K=3"):
        metric.update(torch.zeros(4, 3), torch.zeros(4, dtype=torch.long))


def test_single_candidate_errors_may_be_one_dimensional():
    metric = PoseErrorMetric(CATEGORIES, topk=(1,))
    metric.update(torch.tensor([1.0, 2.0]), torch.tensor([0, 0]))
    assert metric.compute().per_category["bottle"][1] == ErrorStats(
        2, 1.5, {15.0: 100.0, 30.0: 100.0}
    )


def test_bad_input_raises():
    with pytest.raises(ValueError):
        PoseErrorMetric([], topk=(1,))
    with pytest.raises(ValueError):
        PoseErrorMetric(["a", "a"])
    with pytest.raises(ValueError):
        PoseErrorMetric(["a"], topk=(0,))
    metric = PoseErrorMetric(["a"], topk=(1,))
    with pytest.raises(ValueError, match="category_idx"):
        metric.update(torch.zeros(3, 1), torch.zeros(2, dtype=torch.long))
    metric.update(torch.zeros(2, 1), torch.tensor([0, 3]))
    with pytest.raises(ValueError, match="out of range"):
        metric.compute()


def test_reset_and_no_data():
    """After reset (or before any update) every figure is NaN with count 0."""
    metric = PoseErrorMetric(["a"], topk=(1,))
    metric.update(torch.tensor([1.0]), torch.tensor([0]))
    metric.reset()
    with pytest.warns(UserWarning, match="before the ``update``"):
        result = metric.compute()
    assert result.overall[1].count == 0 and math.isnan(result.overall[1].median_deg)
    assert result.to_flat_dict() == {}


def test_many_updates_equal_one_update():
    """Accumulation is exact: splitting the data into batches changes nothing."""
    errors, category = _data(37, seed=3)
    whole = PoseErrorMetric(CATEGORIES)
    whole.update(errors, category)
    batched = PoseErrorMetric(CATEGORIES)
    for start in range(0, 37, 8):
        batched.update(errors[start : start + 8], category[start : start + 8])
    assert _nan_equal(batched.compute(), whole.compute())  # NaN: the empty category


def _nan_equal(a: PoseErrorResult, b: PoseErrorResult) -> bool:
    """Exact equality of every figure, NaN equal to NaN."""
    fa, fb = a.to_flat_dict(include_empty=True), b.to_flat_dict(include_empty=True)
    return fa.keys() == fb.keys() and all(
        fa[k] == fb[k] or (math.isnan(fa[k]) and math.isnan(fb[k])) for k in fa
    )


def test_flips_are_the_share_of_errors_of_150_degrees_or_more():
    metric = PoseErrorMetric(CATEGORIES, topk=(1,))
    metric.update(torch.tensor([10.0, 149.0, 150.0, 179.0]), torch.tensor([0, 0, 0, 0]))
    result = metric.compute()
    assert result.per_category["bottle"][1].flip_pct == 50.0
    assert result.category_mean[1].flip_pct == 50.0  # the only non-empty category
    flat = result.to_flat_dict(prefix="val/unseen/")  # logged beside the accuracies (top-1)
    assert flat["val/unseen/bottle/top1/flip150"] == 50.0
    assert flat["val/unseen/mean/top1/flip150"] == 50.0
