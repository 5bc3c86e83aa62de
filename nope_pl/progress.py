"""Progress that a terminal *and* a log file can show.

On a terminal: a tqdm bar. Elsewhere (a SLURM or ``nohup`` log, a pipe): tqdm's carriage
returns would pile up into one unreadable line, so instead one plain line at most every
``NOPE_PL_PROGRESS_S`` seconds (default 30) with the count, the rate and the time left::

    render: 1200/2052 obj (58%), 21.3 obj/s, 0:00:40 left

The first and the last item always print a line.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

__all__ = ["log_interval_s", "progress_iter", "progress_line"]

T = TypeVar("T")


def log_interval_s() -> float:
    """Seconds between progress lines in a non-terminal (``NOPE_PL_PROGRESS_S``, default 30)."""
    try:
        return max(0.0, float(os.environ.get("NOPE_PL_PROGRESS_S", "30")))
    except ValueError:
        return 30.0


def _clock(seconds: float) -> str:
    seconds = int(max(0, seconds))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


def progress_line(desc: str, done: int, total: int | None, unit: str, elapsed: float,
                  extra: str = "") -> str:
    """``desc: done/total unit (pct%), rate unit/s, H:MM:SS left[, extra]``."""
    rate = done / elapsed if elapsed > 0 else 0.0
    if total:
        left = (total - done) / rate if rate > 0 else float("nan")
        eta = _clock(left) if left == left else "?"
        text = f"{desc}: {done}/{total} {unit} ({100 * done / total:.0f}%), {rate:.1f} {unit}/s, {eta} left"
    else:
        text = f"{desc}: {done} {unit}, {rate:.1f} {unit}/s, {_clock(elapsed)} elapsed"
    return f"{text}, {extra}" if extra else text


def progress_iter(
    iterable: Iterable[T],
    desc: str,
    unit: str = "it",
    total: int | None = None,
    file=None,
) -> Iterator[T]:
    """Iterate with a tqdm bar on a terminal, or periodic plain lines in a log."""
    file = file or sys.stderr
    if total is None:
        try:
            total = len(iterable)  # type: ignore[arg-type]
        except TypeError:
            total = None
    if getattr(file, "isatty", lambda: False)():
        from tqdm.auto import tqdm

        yield from tqdm(iterable, desc=desc, unit=unit, total=total, file=file)
        return
    interval = log_interval_s()
    start = last = time.monotonic()
    done = 0
    for item in iterable:
        yield item
        done += 1
        now = time.monotonic()
        if done == 1 or now - last >= interval or (total is not None and done == total):
            print(progress_line(desc, done, total, unit, now - start), file=file, flush=True)
            last = now
