"""`pose` with nothing known and the elevation estimate's uncertainty summed out
(``reference_frame_marginal``): three banks at the estimate's Gauss-Hermite elevations, one
joint posterior ``p(h, j | q) ∝ w_h exp(-d_hj / T)``, the hypothesis marginalised out."""

from __future__ import annotations

import json

import pytest
import torch

from nope_pl.inference import NopePoseEstimator, read_checkpoint
from nope_pl.inference.cli import main
from nope_pl.models.elevation import ElevationConfig, ElevationHead, save_head
from nope_pl.retrieval import templates_for

T = 0.05  # a fixed temperature: the posterior can be written out by hand


@pytest.fixture(scope="module")
def head(tiny_ckpt, tmp_path_factory):
    """A random elevation head for the tiny model's encoder (meaningless but well-formed)."""
    encoder = read_checkpoint(tiny_ckpt).build().encoder
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("head") / "head"
    save_head(ElevationHead(ElevationConfig(latent_channels=encoder.latent_channels)), path,
              encoder.fingerprint, {})
    return path


def _views(tiny_dataset):
    folder = tiny_dataset / "unseen" / "images" / "000000"
    return folder / "000000_ref.png", [folder / f"{v:06d}_query.png" for v in range(3)]


def test_the_marginal_is_the_given_elevation_banks_weighted_by_hand(tiny_ckpt, tiny_dataset, head):
    """Independent of ``match_pairs_marginal``: each hypothesis's bank is rebuilt through the
    given-elevation path, and the posterior is written out from its distances (the query's
    own elevation off: it is tested with the plain matcher and in the retrieval tests; the
    forward ranking, as written out here)."""
    est = NopePoseEstimator.from_checkpoint(tiny_ckpt, level=0, k=3, temperature=T,
                                            elevation_head=str(head), bank_dtype="float32",
                                            query_elevation="off", two_way=0)
    ref_path, queries = _views(tiny_dataset)
    ref = est.load(ref_path)
    bank = est.reference_bank(ref, estimated_setting="reference_frame_marginal")
    assert bank.template_setting == "reference_frame_marginal" and len(bank.hypotheses) == 3
    e = bank.ref_elevation
    assert e["source"] == "estimated" and len(e["hypotheses"]) == 3
    assert e["hypotheses"][0]["elevation_deg"] == pytest.approx(e["elevation_deg"], abs=0.06)  # the mean
    assert sum(h["prior"] for h in e["hypotheses"]) == pytest.approx(1.0, abs=1e-3)
    elevations = bank.hypothesis_elevation_deg
    assert len(set(elevations)) == 3  # three distinct elevations: the test can tell them apart
    given = [est.reference_bank(ref, ref_polar_deg=90.0 - el) for el in elevations]
    prior = bank.hypothesis_log_weight.exp()
    for path in queries:
        query = est.load(path)
        result = est.match(bank, query)
        d = torch.stack([est.match(g, query).distances for g in given])  # (3, N)
        joint = prior[:, None] * torch.exp(-(d - d.min()) / T)
        joint = joint / joint.sum()
        torch.testing.assert_close(result.prob, joint.sum(0), rtol=1e-4, atol=1e-6)
        j = result.pred_idx
        h = int(joint[:, j].argmax())
        # the answer is the rotation of the top direction under its likelier elevation
        R = templates_for("reference_frame_hint", 0, polar_deg=90.0 - elevations[h]).R_templates[j]
        torch.testing.assert_close(result.R_query_ref, R, atol=1e-5, rtol=0)
        post = [x["posterior"] for x in result.ref_elevation["hypotheses"]]
        assert post == pytest.approx(joint.sum(1).tolist(), abs=1e-3)
        assert result.ref_elevation["top1_elevation_deg"] == elevations[h]
        assert bank.ref_elevation.get("top1_elevation_deg") is None  # the bank is not mutated


def test_pose_cli_writes_the_hypotheses_and_a_video_records_each_frames_elevation(
        tiny_ckpt, tiny_dataset, head, tmp_path):
    ref, queries = _views(tiny_dataset)
    base = ["--ckpt", str(tiny_ckpt), "--ref", str(ref), "--level", "0",
            "--elevation-head", str(head), "--templates", "reference_frame_marginal"]
    assert main([*base, "--query", str(queries[1]), "--out", str(tmp_path / "one")]) == 0
    pose = json.loads((tmp_path / "one" / "pose.json").read_text())
    assert pose["template_setting"] == "reference_frame_marginal" and pose["num_templates"] == 25
    hyps = pose["ref_elevation"]["hypotheses"]
    assert len(hyps) == 3 and sum(h["posterior"] for h in hyps) == pytest.approx(1.0, abs=1e-3)
    assert pose["ref_elevation"]["top1_elevation_deg"] in [h["elevation_deg"] for h in hyps]
    assert (tmp_path / "one" / "pose.png").is_file()
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, q in enumerate(queries):
        (folder / f"f{i}.png").write_bytes(q.read_bytes())
    assert main([*base, "--query-dir", str(folder), "--out", str(tmp_path / "seq")]) == 0
    records = [json.loads(x) for x in (tmp_path / "seq" / "frames.jsonl").read_text().splitlines()]
    assert len(records) == 3
    assert all(r["template_setting"] == "reference_frame_marginal" for r in records)
    assert all(r["ref_elevation_deg"] in [h["elevation_deg"] for h in hyps] for r in records)


@pytest.mark.parametrize("extra, expected", [
    (["--ref-elevation-deg", "30"], "--ref-elevation-deg gives it"),
    (["--elevation-head", "none"], "needs an elevation head"),
])
def test_estimated_settings_refuse_what_contradicts_them(tiny_ckpt, tiny_dataset, head, tmp_path, capsys,
                                                         extra, expected):
    ref, queries = _views(tiny_dataset)
    argv = ["--ckpt", str(tiny_ckpt), "--ref", str(ref), "--query", str(queries[0]), "--level", "0",
            "--elevation-head", str(head), "--templates", "reference_frame_marginal", "--no-figure",
            "--out", str(tmp_path / "o"), *extra]
    assert main(argv) != 0
    err = capsys.readouterr().err
    assert "--templates reference_frame_marginal" in err and expected in err
