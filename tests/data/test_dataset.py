"""Pair datasets and the on-disk reader: protocols, conventions and clear errors."""

import json

import numpy as np
import pytest
import torch

from nope_pl.data.batch import collate_pairs
from nope_pl.data.dataset import DatasetError, EvalPairDataset, TrainPairDataset, read_split
from nope_pl.geometry import relative_rotation


def test_train_pairs_are_all_ordered_view_pairs_in_both_directions(fake_dataset):
    split = read_split(fake_dataset, "train")
    ds = TrainPairDataset(split, split.category_names, serve_images=False)
    assert len(ds) == len(split) * 90  # 10 views, i != j, both directions
    pairs = {tuple(p.tolist()) for p in ds._pairs}
    assert (0, 2, 7) in pairs and (0, 7, 2) in pairs
    assert all(a != b for _, a, b in pairs)


def test_hard_pairs_are_the_large_rotations_repeated(fake_dataset):
    split = read_split(fake_dataset, "train")
    plain = TrainPairDataset(split, split.category_names, serve_images=False)._pairs
    hard = TrainPairDataset(split, split.category_names, serve_images=False,
                            hard_pair_min_deg=120, hard_pair_repeat=3)._pairs

    def angle_deg(obj, a, b):  # the relative rotation's angle, written out: trace = 1 + 2 cos
        R = split.T_cam_obj[obj, b, :3, :3] @ split.T_cam_obj[obj, a, :3, :3].T
        return float(np.degrees(np.arccos(np.clip((float(torch.trace(R)) - 1) / 2, -1, 1))))

    large = [tuple(p.tolist()) for p in plain if angle_deg(*p.tolist()) >= 120]
    assert 0 < len(large) < len(plain)
    assert len(hard) == len(plain) + 2 * len(large)
    counts = {}
    for p in hard.tolist():
        counts[tuple(p)] = counts.get(tuple(p), 0) + 1
    assert all(counts[p] == (3 if p in set(large) else 1) for p in map(tuple, plain.tolist()))
    # None or a repeat of 1: the plain protocol
    same = TrainPairDataset(split, split.category_names, serve_images=False,
                            hard_pair_min_deg=120, hard_pair_repeat=1)._pairs
    assert torch.equal(same, plain)
    with pytest.raises(ValueError, match="hard_pair_min_deg 200"):
        TrainPairDataset(split, split.category_names, serve_images=False, hard_pair_min_deg=200)
    with pytest.raises(ValueError, match="hard_pair_repeat 0"):
        TrainPairDataset(split, split.category_names, serve_images=False, hard_pair_min_deg=90,
                         hard_pair_repeat=0)


def test_eval_pairs_follow_the_paper_protocol_grouped_by_reference(fake_dataset):
    split = read_split(fake_dataset, "unseen")
    ds = EvalPairDataset(split, split.category_names, serve_images=False)
    assert len(ds) == len(split) * 25  # 5 references x 5 queries
    first = ds._pairs[:5]
    assert (first[:, 1] == 0).all() and first[:, 2].tolist() == [5, 6, 7, 8, 9]


def test_sample_carries_the_relative_rotation_convention(fake_dataset):
    split = read_split(fake_dataset, "train")
    ds = TrainPairDataset(split, split.category_names, image_size=16)
    s = ds[3]
    T = split.T_cam_obj[0]
    v_ref, v_query = s.view_idx.tolist()
    expected = relative_rotation(T[v_query, :3, :3], T[v_ref, :3, :3]).float()
    torch.testing.assert_close(s.R_query_ref, expected)
    torch.testing.assert_close(s.R_query_ref @ s.R_ref, s.R_query, atol=1e-5, rtol=0)
    assert s.ref_image.shape == (3, 16, 16) and s.ref_mask.shape == (1, 16, 16)
    # RGB is composited over black: outside the mask every channel is 0
    assert float(s.ref_image[:, s.ref_mask[0] == 0].abs().max()) == 0.0
    batch = collate_pairs([ds[0], ds[1]])
    assert batch.R_query_ref.shape == (2, 3, 3) and batch.ref_latent is None


def test_missing_metadata_names_the_file(tmp_path):
    with pytest.raises(DatasetError, match="metaData_shapeNet.json"):
        read_split(tmp_path, "train")


def test_bad_pose_shape_names_the_file(fake_dataset):
    path = fake_dataset / "train" / "images" / "000001" / "poses.npz"
    np.savez(path, ref=np.zeros((4, 4, 4)), query=np.zeros((5, 4, 4)))
    with pytest.raises(DatasetError, match=r"000001.*poses.npz.*'ref'"):
        read_split(fake_dataset, "train")


def test_missing_image_names_the_file(fake_dataset):
    (fake_dataset / "unseen" / "images" / "000000" / "000003_query.png").unlink()
    split = read_split(fake_dataset, "unseen")
    ds = EvalPairDataset(split, split.category_names)
    with pytest.raises(DatasetError, match="000003_query.png"):
        ds[3]


def test_record_without_required_field_is_reported(fake_dataset):
    meta = fake_dataset / "unseen" / "metaData_shapeNet.json"
    entries = json.loads(meta.read_text())
    del entries[1]["category_name"]
    meta.write_text(json.dumps(entries))
    with pytest.raises(DatasetError, match="record 1 lacks"):
        read_split(fake_dataset, "unseen")
