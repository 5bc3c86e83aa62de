"""`python -m nope_pl pose` with a NOPE checkpoint: outputs, template settings, batch, errors.

The checkpoint is tiny and barely trained (see conftest.py): these tests check the plumbing and
the pose.json schema, not accuracy (the CAD tests check that).
"""

from __future__ import annotations

import csv
import json
import re

import cv2
import numpy as np
import pytest
import torch

from nope_pl.geometry import is_rotation
from nope_pl.inference import NopePoseEstimator, PoseResult
from nope_pl.inference.cli import main


def view(dataset, split, idx, v, kind):
    return str(dataset / split / "images" / f"{idx:06d}" / f"{v:06d}_{kind}.png")


def check_schema(pose: dict, k: int = 5) -> None:
    R = torch.tensor(pose["R_query_ref"])
    assert bool(is_rotation(R, atol=1e-5)), R
    assert len(pose["topk"]) == k
    scores = [c["score"] for c in pose["topk"]]
    assert scores == sorted(scores, reverse=True) and pose["score"] == scores[0]
    assert pose["topk"][0]["R_query_ref"] == pose["R_query_ref"]
    assert [c["rank"] for c in pose["topk"]] == list(range(1, k + 1))
    # k distinct hypotheses: the top-1 first, then each at least 30 degrees from every earlier
    # one; where too few are, the next most probable fill the end of the list
    distinct = pose["distinct"]
    assert len(distinct) == k and distinct[0] == pose["topk"][0]
    assert len({c["template_index"] for c in distinct}) == k
    R_d = torch.tensor([c["R_query_ref"] for c in distinct])
    angle = torch.rad2deg(torch.acos(((torch.einsum("mij,nij->mn", R_d, R_d) - 1) / 2).clamp(-1, 1)))
    far = [bool((angle[j, :j] >= 30 - 1e-3).all()) for j in range(k)]
    assert far == sorted(far, reverse=True), far
    # the confidence: T x the log-probability gap between the top-1 and the best distinct
    # alternative (the second distinct hypothesis where k >= 2)
    assert pose["confidence"] >= 0.0
    if k >= 2:
        gap = pose["temperature"] * np.log(pose["score"] / distinct[1]["score"])
        assert pose["confidence"] == pytest.approx(gap, rel=1e-4, abs=1e-9)
    amb = pose["ambiguity"]
    assert amb["num_modes"] == len(amb["modes"]) >= 1
    assert 0.0 <= amb["normalized_entropy"] <= 1.0 and isinstance(amb["is_ambiguous"], bool)
    assert pose["convention"].endswith("maps reference-camera to query-camera coordinates.")


def test_single_pair_writes_pose_json_and_figure(tiny_ckpt, tiny_dataset, tmp_path, capsys):
    out = tmp_path / "out"
    ref, query = (
        view(tiny_dataset, "unseen", 0, 0, "ref"),
        view(tiny_dataset, "unseen", 0, 2, "query"),
    )
    rc = main(["--ckpt", str(tiny_ckpt), "--ref", ref, "--query", query, "--out", str(out)])
    assert rc == 0
    pose = json.loads((out / "pose.json").read_text())
    check_schema(pose)
    # reference pose unknown: templates from the reference camera alone, full level-2 sphere
    assert pose["template_setting"] == "reference_frame" and pose["num_templates"] == 642
    assert pose["ref_pose_source"] == "assumed" and pose["R_query"] is None
    assert pose["image_size"] == 16  # read from the checkpoint (PairDataModule hparams)
    assert pose["inputs"]["query"]["path"] == query
    assert (out / "pose.png").stat().st_size > 10_000
    assert "R_query_ref (top-1" in capsys.readouterr().out


def test_elevation_hint_restores_the_upper_hemisphere(tiny_ckpt, tiny_dataset, tmp_path):
    out = tmp_path / "out"
    ref, query = (
        view(tiny_dataset, "unseen", 0, 0, "ref"),
        view(tiny_dataset, "unseen", 0, 2, "query"),
    )
    argv = ["--ckpt", str(tiny_ckpt), "--ref", ref, "--query", query, "--out", str(out),
            "--ref-elevation-deg", "30", "--level", "1", "--topk", "3", "--no-figure"]  # fmt: skip
    assert main(argv) == 0
    pose = json.loads((out / "pose.json").read_text())
    check_schema(pose, k=3)
    assert pose["template_setting"] == "reference_frame_hint" and pose["num_templates"] == 89
    # the assumed reference camera sits at elevation 30 degrees (polar 60)
    ref_direction = -torch.tensor(pose["R_ref"])[2]
    assert float(torch.rad2deg(torch.asin(ref_direction[2]))) == pytest.approx(30.0, abs=1e-4)
    assert not (out / "pose.png").exists()


def test_record_gives_benchmark_templates_and_the_error(tiny_ckpt, tiny_dataset, tmp_path):
    out = tmp_path / "out"
    argv = ["--ckpt", str(tiny_ckpt), "--record", f"{tiny_dataset / 'unseen'}:1",
            "--ref-view", "2", "--query-view", "4", "--level", "1", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    pose = json.loads((out / "pose.json").read_text())
    check_schema(pose)
    assert pose["template_setting"] == "benchmark" and pose["ref_pose_source"] == "known"
    with np.load(tiny_dataset / "unseen" / "images" / "000001" / "poses.npz") as npz:
        R_ref, R_query = npz["ref"][2, :3, :3], npz["query"][4, :3, :3]
    np.testing.assert_allclose(pose["ground_truth"]["R_query_ref"], R_query @ R_ref.T, atol=1e-5)
    np.testing.assert_allclose(pose["R_query"], np.array(pose["R_query_ref"]) @ R_ref, atol=1e-5)
    gt = pose["ground_truth"]
    assert 0.0 <= gt["error_deg"] <= 180.0
    assert gt["distinct_error_deg"][0] == gt["topk_error_deg"][0] == gt["error_deg"]
    assert len(gt["distinct_error_deg"]) == 5


def test_no_crop_keeps_whole_images(tiny_ckpt, tiny_dataset, tmp_path):
    out = tmp_path / "out"
    argv = ["--ckpt", str(tiny_ckpt), "--record", f"{tiny_dataset / 'unseen'}:0", "--no-crop",
            "--level", "0", "--no-figure", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    pose = json.loads((out / "pose.json").read_text())
    assert pose["crop_margin"] is None
    assert pose["inputs"]["ref"]["crop_box"] == [0, 0, 16, 16]  # the 16 px view as it is


def test_nope_visual_check_renders_the_record_mesh(tiny_ckpt, cad_split, tmp_path):
    out = tmp_path / "out"
    argv = ["--ckpt", str(tiny_ckpt), "--record", f"{cad_split}:0", "--query-view", "1",
            "--level", "0", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert (out / "check.png").stat().st_size > 5_000


def test_batch_csv_reuses_reference_banks_and_reports_bad_rows(
    tiny_ckpt, tiny_dataset, tmp_path, monkeypatch
):
    folder = tiny_dataset / "unseen" / "images" / "000000"
    rgb = cv2.imread(str(folder / "000000_ref.png"))  # an RGB copy of the reference + a box
    cv2.imwrite(str(tmp_path / "ref_rgb.png"), rgb)
    csv_path = tmp_path / "pairs.csv"
    rows = [
        ("a", f"{folder}/000000_ref.png", f"{folder}/000001_query.png", "", ""),
        ("b", f"{folder}/000000_ref.png", f"{folder}/000002_query.png", "", ""),
        ("c", "ref_rgb.png", f"{folder}/000003_query.png", "2,2,14,14", ""),  # relative path
        ("d", f"{folder}/000000_ref.png", "missing.png", "", ""),
        ("e", f"{folder}/000000_ref.png", f"{folder}/000004_query.png", "", "20"),
    ]
    with csv_path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["id", "ref", "query", "ref_bbox", "ref_elevation_deg"])
        writer.writerows(rows)
    calls = []
    original = NopePoseEstimator.reference_bank
    monkeypatch.setattr(
        NopePoseEstimator, "reference_bank",
        lambda self, *a, **kw: calls.append(a) or original(self, *a, **kw),
    )  # fmt: skip
    out = tmp_path / "out"
    rc = main(
        ["--ckpt", str(tiny_ckpt), "--pairs", str(csv_path), "--level", "0", "--out", str(out)]
    )
    assert rc == 1  # one row failed, the others were written
    for pair_id in "abce":
        check_schema(json.loads((out / pair_id / "pose.json").read_text()))
        assert (out / pair_id / "pose.png").is_file()
    assert not (out / "d").exists()
    assert len(calls) == 3  # rows a and b share one reference bank; c and e differ
    assert (
        json.loads((out / "e" / "pose.json").read_text())["template_setting"]
        == "reference_frame_hint"
    )
    rows = (out / "summary.csv").read_text().splitlines()
    assert rows[0].startswith("id,ref,query,status")
    bad = next(r for r in rows if r.startswith("d,"))
    assert ",error," in bad and "missing.png: file not found" in bad and "line 5" in bad


def image_and_mask(tmp_path, mask_shape=(16, 16), mask_value=255):
    image = np.full((16, 16, 3), 100, np.uint8)
    cv2.imwrite(str(tmp_path / "img.png"), image)
    cv2.imwrite(str(tmp_path / "mask.png"), np.full(mask_shape, mask_value, np.uint8))
    return str(tmp_path / "img.png"), str(tmp_path / "mask.png")


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("missing_query", r"--query .*absent\.png: file not found"),
        ("empty_mask", r"--query-mask .*mask\.png.*mask is empty"),
        ("mask_size", r"--query-mask .*mask\.png: mask size 8x8 does not match .* 16x16"),
        ("bbox_outside", r"--query-bbox \(4, 4, 40, 12\): outside the image"),
        ("no_ckpt_no_default", r"--ckpt is required: this installation has no default model"),
        ("missing_ckpt", r"--ckpt .*none\.ckpt: checkpoint not found"),
        ("pairs_and_ref", r"--pairs replaces --ref/--query"),
        ("missing_pairs", r"--pairs .*none\.csv: file not found"),
        ("bad_column", r"unknown column\(s\) \['pose'\]"),
        ("bad_record", r"--record .*: expected SPLIT_DIR:IDX"),
        ("bad_ref_pose", r"--ref-pose .*pose\.npy: the 3x3 block is not a rotation"),
    ],
)
def test_bad_inputs_give_clear_errors(tiny_ckpt, tmp_path, capsys, monkeypatch, case, expected):
    image, mask = image_and_mask(
        tmp_path, mask_shape=(8, 8) if case == "mask_size" else (16, 16),
        mask_value=0 if case == "empty_mask" else 255,
    )  # fmt: skip
    argv = [
        "--ckpt",
        str(tiny_ckpt),
        "--ref",
        image,
        "--query",
        image,
        "--out",
        str(tmp_path / "o"),
    ]
    if case == "missing_query":
        argv[argv.index("--query") + 1] = str(tmp_path / "absent.png")
    elif case in ("empty_mask", "mask_size"):
        argv += ["--query-mask", mask]
    elif case == "bbox_outside":
        argv += ["--query-bbox", "4,4,40,12"]
    elif case == "no_ckpt_no_default":  # an installation without the shipped default model
        from nope_pl.inference import shipped

        monkeypatch.setattr(shipped, "MODELS_DIR", tmp_path / "no_models")
        argv = argv[2:]
    elif case == "missing_ckpt":
        argv[1] = str(tmp_path / "none.ckpt")
    elif case == "pairs_and_ref":
        argv += ["--pairs", "p.csv"]
    elif case == "missing_pairs":
        argv = [*argv[:2], "--pairs", str(tmp_path / "none.csv"), "--out", str(tmp_path / "o")]
    elif case == "bad_column":
        (tmp_path / "p.csv").write_text("ref,query,pose\na.png,b.png,x\n")
        argv = [*argv[:2], "--pairs", str(tmp_path / "p.csv"), "--out", str(tmp_path / "o")]
    elif case == "bad_record":
        argv += ["--record", "no_index_here"]
    elif case == "bad_ref_pose":
        np.save(tmp_path / "pose.npy", np.diag([1.0, 1.0, -1.0]))  # a reflection
        argv += ["--ref-pose", str(tmp_path / "pose.npy")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ")
    assert re.search(expected, err), err


@pytest.mark.parametrize(
    ("flag", "value"),
    [("--template-level", "7"), ("--topk", "0"), ("--ref-elevation-deg", "120"), ("--two-way", "-1")],
)
def test_out_of_range_options_are_usage_errors(tmp_path, capsys, flag, value):
    with pytest.raises(SystemExit) as exit_info:
        main(["--ref", "r.png", "--query", "q.png", "--out", str(tmp_path), flag, value])
    assert exit_info.value.code == 2 and f"{flag} {value}" in capsys.readouterr().err


def test_python_api_matches_several_queries_against_one_bank(tiny_ckpt, tiny_dataset):
    est = NopePoseEstimator.from_checkpoint(tiny_ckpt, level=0, k=3)
    folder = tiny_dataset / "unseen" / "images" / "000000"
    bank = est.reference_bank(est.load(folder / "000000_ref.png"), ref_polar_deg=60.0)
    results = [est.match(bank, est.load(folder / f"{v:06d}_query.png")) for v in range(3)]
    assert all(isinstance(r, PoseResult) for r in results)
    assert bank.template_setting == "reference_frame_hint" and bank.bank.num_templates == 25
    for r in results:
        assert r.topk_idx.shape == (3,) and abs(float(r.prob.sum()) - 1) < 1e-5
        torch.testing.assert_close(r.R_query_ref, bank.bank.R_templates[0, r.pred_idx])


def test_two_way_rescores_the_candidates_and_is_recorded(tiny_ckpt, tiny_dataset, tmp_path):
    """``--two-way K`` / ``NopePoseEstimator(two_way=K)``: the forward top-K re-ranked by the
    summed forward and backward distances (written out with the U-Net), ``two_way`` in
    pose.json; the distribution is still one over every template."""
    from nope_pl.retrieval.matching import squared_l2_distances

    folder = tiny_dataset / "unseen" / "images" / "000000"
    plain = NopePoseEstimator.from_checkpoint(tiny_ckpt, level=0, k=6, temperature=0.05, bank_dtype="float32",
                                              two_way=0)
    both = NopePoseEstimator.from_checkpoint(tiny_ckpt, level=0, k=3, temperature=0.05, bank_dtype="float32",
                                             two_way=6, mirror_pair=False)
    ref = plain.load(folder / "000000_ref.png")
    bank = plain.reference_bank(ref, ref_polar_deg=60.0)
    query = plain.load(folder / "000001_query.png")
    forward, result = plain.match(bank, query), both.match(bank, query)
    R = bank.bank.R_templates[0, forward.topk_idx]  # (6, 3, 3)
    with torch.no_grad():
        q, z = plain.encode(query.image), bank.ref_latent
        d_back = squared_l2_distances(z, plain.model.unet(q.expand(6, -1, -1, -1), R.transpose(-1, -2))[None])[0]
    expected = forward.topk_idx[(forward.distances[forward.topk_idx] + d_back).argsort(stable=True)[:3]]
    assert result.topk_idx.tolist() == expected.tolist()
    assert result.two_way == 6 and forward.two_way == 0
    assert abs(float(result.prob.sum()) - 1) < 1e-5 and result.prob.shape == forward.prob.shape
    out = tmp_path / "o"
    assert main(["--ckpt", str(tiny_ckpt), "--ref", str(folder / "000000_ref.png"), "--query",
                 str(folder / "000001_query.png"), "--ref-elevation-deg", "30", "--template-level", "0",
                 "--two-way", "4", "--no-figure", "--out", str(out)]) == 0
    assert json.loads((out / "pose.json").read_text())["two_way"] == 4
    assert NopePoseEstimator.from_checkpoint(tiny_ckpt, level=0).two_way == 40  # pose's default


def test_mirror_pair_reads_the_flipped_pair_too_and_is_recorded(tiny_ckpt, tiny_dataset, tmp_path):
    """``mirror_pair`` (pose's default): the two-way candidates re-ranked by the forward,
    backward and both mirrored distances, the flipped images encoded here; ``mirror_pair`` in
    pose.json; ``--no-mirror-pair`` is two-way alone."""
    from nope_pl.retrieval.two_way import backward_distances, mirrored_distances

    folder = tiny_dataset / "unseen" / "images" / "000000"
    plain = NopePoseEstimator.from_checkpoint(tiny_ckpt, level=0, k=6, temperature=0.05, bank_dtype="float32",
                                              two_way=0)
    four = NopePoseEstimator.from_checkpoint(tiny_ckpt, level=0, k=3, temperature=0.05, bank_dtype="float32",
                                             two_way=6)
    assert four.mirror_pair and four.reads_mirrored_pair and not plain.reads_mirrored_pair
    ref = plain.load(folder / "000000_ref.png")
    query = plain.load(folder / "000001_query.png")
    bank = four.reference_bank(ref, ref_polar_deg=60.0)
    forward, result = plain.match(bank, query), four.match(bank, query)
    R = bank.bank.R_templates[0, forward.topk_idx][None]  # (1, 6, 3, 3)
    with torch.no_grad():
        q, z = plain.encode(query.image), bank.ref_latent
        q_m, z_m = plain.encode(query.image.flip(-1)), plain.encode(ref.image.flip(-1))
        total = (forward.distances[forward.topk_idx] + backward_distances(plain.model.unet, z, q, R)[0]
                 + mirrored_distances(plain.model.unet, z_m, q_m, R)[0])
    torch.testing.assert_close(bank.ref_latent_mirror, z_m)
    assert result.topk_idx.tolist() == forward.topk_idx[total.argsort(stable=True)[:3]].tolist()
    assert result.mirror_pair and not forward.mirror_pair
    for flag, expected in (([], True), (["--no-mirror-pair"], False)):
        out = tmp_path / f"o{len(flag)}"
        assert main(["--ckpt", str(tiny_ckpt), "--ref", str(folder / "000000_ref.png"), "--query",
                     str(folder / "000001_query.png"), "--ref-elevation-deg", "30", "--template-level", "0",
                     *flag, "--no-figure", "--out", str(out)]) == 0
        assert json.loads((out / "pose.json").read_text())["mirror_pair"] is expected
