"""Progress that a terminal *and* a log file can show.

On a terminal: a tqdm bar. Elsewhere (a SLURM or ``nohup`` log, a pipe): tqdm's carriage
returns would pile up into one unreadable line, so instead one plain line at most every
``NOPE_PL_PROGRESS_S`` seconds (default 30) with the count, the rate and the time left::

    render: 1200/2052 obj (58%), 21.3 obj/s, 0:00:40 left

The first and the last item always print a line. The rate (and so the time left) is that of
the items since the previous line, so a job that was paused (``kill -STOP``) or slowed by a
neighbour shows its current pace, not its average since the start.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

__all__ = ["Progress", "log_interval_s", "progress_iter", "progress_line"]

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


def _rate(rate: float, unit: str) -> str:
    """``2.5 step/s``; below one item a second ``25.0 s/batch`` (``0.0 batch/s`` says nothing)."""
    return f"{1 / rate:.1f} s/{unit}" if 0 < rate < 1 else f"{rate:.1f} {unit}/s"


def progress_line(desc: str, done: int, total: int | None, unit: str, elapsed: float,
                  extra: str = "", rate: float | None = None) -> str:
    """``desc: done/total unit (pct%), rate unit/s (or s/unit), H:MM:SS left[, extra]``; ``rate`` defaults
    to the average since the start (``done / elapsed``)."""
    if rate is None:
        rate = done / elapsed if elapsed > 0 else 0.0
    if total:
        left = (total - done) / rate if rate > 0 else float("nan")
        eta = _clock(left) if left == left else "?"
        text = f"{desc}: {done}/{total} {unit} ({100 * done / total:.0f}%), {_rate(rate, unit)}, {eta} left"
    else:
        text = f"{desc}: {done} {unit}, {_rate(rate, unit)}, {_clock(elapsed)} elapsed"
    return f"{text}, {extra}" if extra else text


class Progress:
    """A counter shown as a tqdm bar on a terminal, as periodic lines elsewhere.

    ``update(n)`` after every ``n`` finished items, ``close()`` at the end (or use it as a
    context manager). ``disable=True`` shows nothing.
    """

    def __init__(self, total: int | None, desc: str, unit: str = "it", file=None,
                 disable: bool = False) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.file = file or sys.stderr
        self.disable = disable
        self.done = 0
        self._bar = None
        if not disable and getattr(self.file, "isatty", lambda: False)():
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, desc=desc, unit=unit, file=self.file)
        self._interval = log_interval_s()
        self._start = self._last = time.monotonic()
        self._done_at_last = 0

    def update(self, n: int = 1) -> None:
        self.done += n
        if self.disable:
            return
        if self._bar is not None:
            self._bar.update(n)
            return
        now = time.monotonic()
        first = self.done == n
        if first or now - self._last >= self._interval or self.done == self.total:
            # the pace since the previous line (the first line: since the start)
            window = now - self._last
            rate = (self.done - self._done_at_last) / window if window > 0 else None
            print(progress_line(self.desc, self.done, self.total, self.unit, now - self._start,
                                rate=rate), file=self.file, flush=True)
            self._last, self._done_at_last = now, self.done

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def progress_iter(
    iterable: Iterable[T],
    desc: str,
    unit: str = "it",
    total: int | None = None,
    file=None,
) -> Iterator[T]:
    """Iterate with a :class:`Progress` (a tqdm bar on a terminal, periodic lines in a log)."""
    if total is None:
        try:
            total = len(iterable)  # type: ignore[arg-type]
        except TypeError:
            total = None
    with Progress(total, desc, unit, file) as progress:
        for item in iterable:
            yield item
            progress.update(1)
