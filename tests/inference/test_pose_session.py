"""`PoseSession`: what `python -m nope_pl pose` runs, called from Python.

The same pair through the session and through the CLI gives the same pose.json; the session's
errors name its parameters (``ref_pose``, ``template_level``), the CLI's the flags of the same check.
"""

from __future__ import annotations

import json

import pytest

from nope_pl.inference.cli import main
from nope_pl.inference.images import InputError
from nope_pl.inference.session import PairSpec, PoseOptions, PoseSession


def view(dataset, split, idx, v, kind):
    return str(dataset / split / "images" / f"{idx:06d}" / f"{v:06d}_{kind}.png")


def test_session_and_cli_write_the_same_pose(tiny_ckpt, tiny_dataset, tmp_path):
    ref, query = view(tiny_dataset, "unseen", 0, 0, "ref"), view(tiny_dataset, "unseen", 0, 2, "query")
    session = PoseSession(PoseOptions(ckpt=str(tiny_ckpt), template_level=1, topk=3, figures=False))
    record = session.run(PairSpec(id="", ref=ref, query=query, ref_elevation_deg=30.0), tmp_path / "lib")
    assert json.loads((tmp_path / "lib" / "pose.json").read_text()) == record
    assert not (tmp_path / "lib" / "pose.png").exists()
    argv = ["--ckpt", str(tiny_ckpt), "--ref", ref, "--query", query, "--ref-elevation-deg", "30",
            "--template-level", "1", "--topk", "3", "--no-figure", "--out", str(tmp_path / "cli")]
    assert main(argv) == 0
    cli = json.loads((tmp_path / "cli" / "pose.json").read_text())
    assert cli["R_query_ref"] == record["R_query_ref"] and cli["topk"] == record["topk"]
    assert record["template_setting"] == "reference_frame_hint" and record["num_templates"] == 89
    # a second query of the same reference reuses its bank
    session.run(PairSpec(id="", ref=ref, query=view(tiny_dataset, "unseen", 0, 3, "query"),
                         ref_elevation_deg=30.0), tmp_path / "lib2")
    assert len(session._banks) == 1


def test_session_errors_name_parameters_and_the_cli_names_flags(tiny_ckpt, tiny_dataset, tmp_path, capsys):
    ref, query = view(tiny_dataset, "unseen", 0, 0, "ref"), view(tiny_dataset, "unseen", 0, 2, "query")
    with pytest.raises(InputError, match=r"^template_level 7: icosphere levels are 0-4"):
        PoseSession(PoseOptions(ckpt=str(tiny_ckpt), template_level=7))
    session = PoseSession(PoseOptions(ckpt=str(tiny_ckpt), templates="benchmark", figures=False))
    with pytest.raises(InputError, match=r"templates benchmark: .*\(ref_pose or a record view\)"):
        session.run(PairSpec(id="", ref=ref, query=query), tmp_path / "out")
    with pytest.raises(InputError, match=r"^ref_pose .*missing.npy: file not found"):
        session.run(PairSpec(id="", ref=ref, query=query, ref_pose=str(tmp_path / "missing.npy")), tmp_path / "o")
    argv = ["--ckpt", str(tiny_ckpt), "--ref", ref, "--query", query, "--templates", "benchmark",
            "--out", str(tmp_path / "cli")]
    assert main(argv) == 2
    assert "--templates benchmark: " in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--ckpt", str(tiny_ckpt), "--query", query, "--level", "7", "--out", str(tmp_path / "x")])
    # --level is the old name of --template-level: still taken, the message names the new one
    assert "--template-level 7: icosphere levels are 0-4" in capsys.readouterr().err


def test_exposure_match_brings_a_dark_query_back_and_records_the_gain(tiny_ckpt, tiny_dataset, tmp_path):
    """``--exposure-match`` brings any query to the reference's brightness: the query and the
    same query darkened by 0.5 give the same pose, and the gains recorded differ by 2x."""
    import cv2

    ref, query = view(tiny_dataset, "unseen", 0, 0, "ref"), view(tiny_dataset, "unseen", 0, 2, "query")
    rgba = cv2.imread(query, cv2.IMREAD_UNCHANGED)
    dark = rgba.copy()
    dark[..., :3] = (rgba[..., :3] * 0.5).round().astype(rgba.dtype)
    cv2.imwrite(str(tmp_path / "dark.png"), dark)
    # the forward ranking: what is checked is the query's exposure; the re-scoring readings
    # (two-way, the mirrored pair) of this meaningless tiny model turn on near-ties that the
    # 8-bit rounding of the darkened file can tip
    common = ["--ckpt", str(tiny_ckpt), "--ref", ref, "--ref-elevation-deg", "30",
              "--template-level", "1", "--no-figure", "--two-way", "0"]
    records = {}
    for name, q, extra in (("plain", query, []), ("matched", query, ["--exposure-match"]),
                           ("dark", str(tmp_path / "dark.png"), ["--exposure-match"])):
        assert main([*common, "--query", q, *extra, "--out", str(tmp_path / name)]) == 0
        records[name] = json.loads((tmp_path / name / "pose.json").read_text())
    assert "exposure_gain" not in records["plain"]
    assert records["dark"]["exposure_gain"] == pytest.approx(2 * records["matched"]["exposure_gain"], rel=0.05)
    assert records["dark"]["R_query_ref"] == records["matched"]["R_query_ref"]  # a template: exact
