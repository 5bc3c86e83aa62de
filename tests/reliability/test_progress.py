"""Progress lines in logs: what a SLURM or nohup log shows of a long job."""

from __future__ import annotations

import io

from nope_pl.progress import Progress, progress_iter, progress_line


def test_a_log_gets_lines_with_count_rate_and_eta(monkeypatch):
    monkeypatch.setenv("NOPE_PL_PROGRESS_S", "0")
    log = io.StringIO()  # not a terminal
    assert list(progress_iter(range(3), "encode train", "batch", file=log)) == [0, 1, 2]
    lines = log.getvalue().splitlines()
    assert len(lines) == 3 and lines[-1].startswith("encode train: 3/3 batch (100%), ")
    assert "batch/s" in lines[-1] and "left" in lines[-1] and "\r" not in log.getvalue()


def test_lines_are_throttled_but_first_and_last_always_print(monkeypatch):
    monkeypatch.setenv("NOPE_PL_PROGRESS_S", "3600")
    log = io.StringIO()
    with Progress(100, "render", "obj", file=log) as p:
        for _ in range(10):
            p.update(10)
    lines = log.getvalue().splitlines()
    assert [line.split(" (")[0] for line in lines] == ["render: 10/100 obj", "render: 100/100 obj"]


def test_unknown_total_and_extra_fields():
    assert progress_line("fit", 5, None, "step", 2.0, "train/loss 0.1") == \
        "fit: 5 step, 2.5 step/s, 0:00:02 elapsed, train/loss 0.1"
