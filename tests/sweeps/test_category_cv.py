"""Cross-validation over held-out training categories (nope_pl.sweeps.category_cv): the folds,
and how one fold's ``fit`` is run, skipped when done and resumed when interrupted."""

from __future__ import annotations

import json
import stat
import subprocess
import sys

import pytest
import yaml

from nope_pl.render import TRAIN_CATEGORIES, UNSEEN_CATEGORIES
from nope_pl.sweeps.category_cv import (
    category_folds,
    fit_fold,
    fold_run_dir,
    fold_version_dir,
    last_val,
)


def test_folds_deal_every_training_category_once_and_seeded_folds_differ():
    fixed = category_folds(4)
    assert fixed[0] == ["airplane", "chair", "rifle", "watercraft"]  # the round-robin of the docs
    seeded = category_folds(4, seed=1)
    for folds in (fixed, seeded):
        assert sorted(c for f in folds for c in f) == sorted(TRAIN_CATEGORIES)
        assert [len(f) for f in folds] == [4, 3, 3, 3]
    assert seeded == category_folds(4, seed=1)  # deterministic
    assert {frozenset(f) for f in seeded}.isdisjoint({frozenset(f) for f in fixed})
    every = category_folds(4, "all")
    assert sorted(c for f in every for c in f) == sorted([*TRAIN_CATEGORIES, *UNSEEN_CATEGORIES])
    with pytest.raises(ValueError, match="categories 'some'"):
        category_folds(4, "some")
    with pytest.raises(ValueError, match="folds 1"):
        category_folds(1)


def _fake_python(tmp_path, fail: bool = False):
    """An executable standing in for ``python``: records its arguments, writes a metrics file
    and the done marker into the fold's version dir (read from the overlay), or fails."""
    script = tmp_path / "fake_python"
    script.write_text(f"""#!{sys.executable}
import sys, json, pathlib, yaml
calls = pathlib.Path({str(tmp_path / 'calls.jsonl')!r})
with calls.open("a") as f:
    f.write(json.dumps(sys.argv[1:]) + "\\n")
if {fail!r}:
    print("boom"); sys.exit(3)
overlay = yaml.safe_load(pathlib.Path(next(a for a in sys.argv if a.endswith("overlay.yaml"))).read_text())
version = pathlib.Path(overlay["trainer"]["default_root_dir"]) / "cv" / "version_0"
version.mkdir(parents=True, exist_ok=True)
(version / "metrics.csv").write_text("step,val/held_out/x,val/novel_instances/y\\n10,1.0,\\n20,2.0,5.0\\n")
(version / "done.txt").write_text("ok")
""")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return str(script)


def _calls(tmp_path):
    path = tmp_path / "calls.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.is_file() else []


def test_a_fold_runs_fit_with_its_overlay_then_is_skipped_and_resumes(tmp_path):
    py = _fake_python(tmp_path)
    fold = tmp_path / "fold0"
    version = fit_fold(fold, ["a.yaml", "b.yaml"], ["chair", "lamp"], py, "done.txt", cwd=tmp_path,
                       extra_init_args="    monitor_split: held_out\n")
    assert version == fold / "cv" / "version_0"
    # where the studies' readers look for a fold's run is where fit_fold logs it
    assert fold_run_dir(tmp_path, "unet_cv", "r", 3) == tmp_path / "runs" / "unet_cv" / "r" / "fold3"
    assert fold_version_dir(tmp_path, "unet_cv", "r", 3) == fold_run_dir(tmp_path, "unet_cv", "r", 3) / "cv" / "version_0"
    (call,) = _calls(tmp_path)
    assert call[:6] == ["-m", "nope_pl", "fit", "--config", "a.yaml", "--config"]
    assert "--ckpt_path" not in call
    overlay = yaml.safe_load((fold / "overlay.yaml").read_text())
    assert overlay["data"]["init_args"] == {"eval_splits": ["novel_instances"],
                                            "hold_out_categories": ["chair", "lamp"]}
    assert overlay["model"]["init_args"] == {"monitor_split": "held_out"}
    assert overlay["trainer"]["logger"][0]["init_args"]["version"] == 0
    assert last_val(version) == {"val/held_out/x": 2.0, "val/novel_instances/y": 5.0}
    fit_fold(fold, ["a.yaml"], ["chair"], py, "done.txt", cwd=tmp_path)  # done: not run again
    assert len(_calls(tmp_path)) == 1
    # interrupted (a last.ckpt, no done marker): resumed with --ckpt_path last
    (version / "done.txt").unlink()
    (version / "checkpoints").mkdir()
    (version / "checkpoints" / "last.ckpt").write_text("")
    fit_fold(fold, ["a.yaml"], ["chair"], py, "done.txt", cwd=tmp_path)
    assert _calls(tmp_path)[-1][-2:] == ["--ckpt_path", "last"]


def test_a_failed_fold_names_its_log(tmp_path):
    with pytest.raises(subprocess.CalledProcessError) as e:
        fit_fold(tmp_path / "fold1", ["a.yaml"], ["chair"], _fake_python(tmp_path, fail=True),
                 "done.txt", cwd=tmp_path)
    assert str(tmp_path / "fold1" / "fit.log") in e.value.output
    assert "boom" in (tmp_path / "fold1" / "fit.log").read_text()


def test_recorded_folds_are_reused_only_for_the_same_study(tmp_path):
    """A study's committed results JSON carries its finished folds to a fresh clone; a record
    of other configs or other folds is refused with the file named, never mixed in."""
    from nope_pl.sweeps.category_cv import recorded_folds

    folds = category_folds(4)
    path = tmp_path / "recipe.json"
    assert recorded_folds(path, ["a.yaml"], folds) == {}  # nothing recorded yet
    row = {"fold": 1, "held_out_categories": folds[1], "val/held_out/mean/top1/acc30": 30.0}
    path.write_text(json.dumps({"recipe": "r", "configs": ["a.yaml"], "folds": [row]}))
    assert recorded_folds(path, ["a.yaml"], folds) == {1: row}
    with pytest.raises(ValueError, match=r"recipe\.json: recorded with configs"):
        recorded_folds(path, ["a.yaml", "b.yaml"], folds)
    with pytest.raises(ValueError, match="fold 1 held out"):
        recorded_folds(path, ["a.yaml"], category_folds(4, seed=1))
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not a cross-validation record"):
        recorded_folds(path, ["a.yaml"], folds)


def test_elevation_readings_score_a_head_against_the_true_elevations():
    import torch

    from nope_pl.models.elevation import ElevationConfig, ElevationHead
    from nope_pl.sweeps.category_cv import ElevationViews, elevation_readings

    head = ElevationHead(ElevationConfig(bins=18))
    with torch.no_grad():  # half its mass on 40-45 degrees, half on 50-55, whatever the view
        for p in head.parameters():
            p.zero_()
        head.classifier.bias[8] = head.classifier.bias[10] = 50.0
    truth = torch.tensor([47.5, 47.5, 57.5, 17.5])
    views = ElevationViews(torch.zeros(4, 4, 16, 16), torch.zeros(4, 4, 16, 16), truth)
    r = elevation_readings(head, views)
    # mean 47.5, std 5: errors 0, 0, 10, 30 -> MAE 10, z 0, 0, 2, 6
    assert r["mae_deg"] == r["mae_flipped_deg"] == r["mae_mirror_average_deg"] == 10.0
    assert r["within10_pct"] == 75.0 and r["mean_std_deg"] == 5.0
    assert r["inside_hypotheses_pct"] == 50.0  # |z| <= sqrt(3) for the first two only
    assert r["rms_error_over_std"] == pytest.approx((40 / 4) ** 0.5, abs=0.01)
