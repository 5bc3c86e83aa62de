"""``scripts/reproduce_results.sh`` resumes: a re-run after a failure redoes only what is missing.

The script chains about three hours of fits, tests and sweeps; a killed run must not start over.
Here ``PY`` is a stand-in interpreter that records each call and writes what the real command
would (a run's ``version_N`` folder with ``last.ckpt`` / ``best.ckpt`` / ``val_summary.md``, a
test's ``results.*``, a sweep's JSON), so the script's own bookkeeping is tested in a second:
which step is skipped, which fit resumes (``--ckpt_path last`` in the run's own folder), and
which checkpoint each later step reads (the run's ``best.ckpt``, chosen on the novel instances).
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).parents[2]

FAKE_PY = r'''#!/usr/bin/env python3
import os, pathlib, re, sys
a = sys.argv[1:]
with open(os.environ["CALLS"], "a") as f:
    f.write(" ".join(a) + "\n")
if a[:2] == ["-m", "nope_pl"] and a[2] in ("fit", "test"):
    lg = a[a.index("--trainer.logger") + 1]
    d = pathlib.Path(re.search(r"save_dir: ([^,]+),", lg).group(1)) / re.search(r"name: ([^}]+)}", lg).group(1)
    versions = sorted(d.glob("version_*"))
    resume = a[2] == "fit" and "last" in a and versions and (versions[-1] / "checkpoints/last.ckpt").exists()
    v = versions[-1] if resume else d / f"version_{len(versions)}"
    (v / "checkpoints").mkdir(parents=True, exist_ok=True)
    if a[2] == "fit":
        (v / "checkpoints/last.ckpt").write_text("resumed" if resume else "new")
        (v / "checkpoints/best.ckpt").write_text("x")
        if os.environ.get("FAIL") == d.name:
            sys.exit(1)  # killed before the run finished: no val_summary.md
        (v / "val_summary.md").write_text("done")
    else:
        for ext in ("md", "json", "csv"):
            (v / f"results.{ext}").write_text(d.name)
elif a[:3] == ["-m", "nope_pl", "sweep"]:
    out = pathlib.Path(a[a.index("--out") + 1])
    out.mkdir(parents=True, exist_ok=True)
    (out / "occlusion.json").write_text("{}")
else:
    print("ran", a[0])
'''


def _run(tmp_path: Path, **env: str) -> subprocess.CompletedProcess:
    py = tmp_path / "py"
    py.write_text(FAKE_PY)
    py.chmod(0o755)
    environ = {**os.environ, "PY": str(py), "OUT": str(tmp_path / "out"), "CALLS": str(tmp_path / "calls.log"), **env}
    return subprocess.run(["bash", str(ROOT / "scripts/reproduce_results.sh")], env=environ,
                          capture_output=True, text=True, timeout=120)


def _calls(tmp_path: Path) -> list[str]:
    path = tmp_path / "calls.log"
    lines = path.read_text().splitlines() if path.exists() else []
    path.unlink(missing_ok=True)
    return lines


def test_a_rerun_after_a_failed_fit_resumes_it_and_redoes_nothing_else(tmp_path):
    failed = _run(tmp_path, FAIL="pizza_6d")
    assert failed.returncode != 0
    first = _calls(tmp_path)
    assert [c.split()[2] for c in first] == ["fit", "test", "fit", "test", "fit"]  # stopped at the 6D fit

    done = _run(tmp_path)
    assert done.returncode == 0, done.stderr
    second = _calls(tmp_path)
    # NOPE and the axis-angle PIZZA are not trained or tested again; the 6D fit resumes its run
    assert not any("configs/quickstart.yaml --trainer.default_root_dir" in c for c in second)
    assert not any("pizza_axis_angle" in c and " fit " in f" {c} " for c in second)
    assert second[0].split()[2] == "fit" and "rotation_head 6d" in second[0] and "--ckpt_path last" in second[0]
    runs = tmp_path / "out/runs"
    assert (runs / "pizza_6d/version_0/checkpoints/last.ckpt").read_text() == "resumed"
    assert not (runs / "pizza_6d/version_1").exists()
    # every later step reads each run's best.ckpt from the script's own run folders
    sweep = next(c for c in second if " sweep " in c)
    for name in ("nope", "pizza_axis_angle", "pizza_6d"):
        assert f"{runs}/{name}/version_0/checkpoints/best.ckpt" in sweep
    out = tmp_path / "out"
    for name in ("nope_quickstart_table1", "pizza_axis_angle_quickstart_table1", "pizza_6d_quickstart_table1",
                 "prior_identity_quickstart_table1", "prior_random_template_quickstart_table1", "nope_2x_table1"):
        assert (out / f"{name}.json").is_file(), name
    assert (out / "occlusion_quickstart/occlusion.json").is_file()
    assert (out / "reference_frame_analysis.txt").read_text().startswith("ran scripts/reference_frame_analysis.py")

    again = _run(tmp_path)
    assert again.returncode == 0, again.stderr
    assert _calls(tmp_path) == []  # everything there: nothing runs
