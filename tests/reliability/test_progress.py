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


def test_the_rate_is_the_pace_since_the_previous_line(monkeypatch):
    """A job stopped for an hour after its first 10 items: once it runs again at 1 item/s, the
    next line says 1.0 obj/s and the true time left, not the average since the start."""
    import nope_pl.progress as progress

    now = [0.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: now[0])
    monkeypatch.setenv("NOPE_PL_PROGRESS_S", "5")
    log = io.StringIO()
    p = Progress(100, "render", "obj", file=log)
    for t, n in ((10.0, 10), (3620.0, 10), (3630.0, 10)):  # 10 in 10 s; an hour stopped; 10 in 10 s
        now[0] = t
        p.update(n)
    lines = log.getvalue().splitlines()
    assert lines[0] == "render: 10/100 obj (10%), 1.0 obj/s, 0:01:30 left"
    assert lines[2] == "render: 30/100 obj (30%), 1.0 obj/s, 0:01:10 left"  # the average: 0.0 obj/s, 2:21:10


def test_an_explicit_rate_overrides_the_average():
    assert progress_line("x", 5, 10, "it", 100.0, rate=1.0) == "x: 5/10 it (50%), 1.0 it/s, 0:00:05 left"
    # slower than one a second: seconds per item (a test batch of 337 templates takes ~25 s)
    assert progress_line("test", 2, 21, "batch", 50.0) == "test: 2/21 batch (10%), 25.0 s/batch, 0:07:55 left"


def test_fit_lines_give_the_pace_since_the_previous_line(monkeypatch, capsys):
    """Training paused for an hour (a measurement beside it): the line after it shows the
    pace at which the steps now run, not the average dragged down by the pause."""
    from types import SimpleNamespace

    import nope_pl.lit.callbacks as callbacks

    now = [0.0]
    monkeypatch.setattr(callbacks.time, "monotonic", lambda: now[0])
    cb = callbacks.LogProgress(interval_s=5, force=True)
    trainer = SimpleNamespace(global_step=0, max_steps=1000, callback_metrics={}, is_global_zero=True)
    cb.on_train_start(trainer, None)
    for t, step in ((1.0, 1), (11.0, 21), (3611.0, 41), (3621.0, 61)):  # 2 step/s; an hour stopped
        now[0], trainer.global_step = t, step
        cb.on_train_batch_end(trainer, None, None, None, step - 1)
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == "fit: 21/1000 step (2%), 2.0 step/s, 0:08:09 left"
    assert lines[3] == "fit: 61/1000 step (6%), 2.0 step/s, 0:07:49 left"  # the average: 0.017 step/s
