"""The one progress display of every command (run, compare, sweep, suite, limit-cycle, study).

On a terminal: a bar redrawn in place. Otherwise (a pipe, a log file, CI): one plain line every
``interval`` seconds of wall time and a last one when the work ends, never a bar. The count is
what the user asked for (cells, cases, runs, walks, or simulated seconds); hidden work (a sweep's
reference run) is not counted but its time is in the estimate. The time left is estimated from
the work finished so far, ``elapsed * (total - done) / done``, and reads "estimating" until
something has finished.

Plain Python (floor 0): no Drake, no numpy.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "format_seconds"]


def format_seconds(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``1 h 02 min`` (whole seconds)."""
    s = int(round(max(seconds, 0.0)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {(s % 3600) // 60:02d} min"


class Progress:
    """Progress of ``total`` units of work (cells, cases, runs, or simulated seconds).

    Args:
        total: the work asked for, in ``unit``.
        unit: what is counted ("cells", "cases", "runs", "walks", "s simulated").
        enabled: False draws nothing (``--quiet``).
        stream: where to draw (default ``sys.stderr``); its ``isatty()`` picks bar or lines.
        interval: wall seconds between two plain lines (not on a terminal).
        label: a prefix for every line (e.g. the command or the scenario).
        clock: wall clock [s] (``time.perf_counter``; replaceable in tests).
    """

    #: Minimum wall time between two redraws of the bar on a terminal [s].
    REDRAW = 0.1

    def __init__(
        self,
        total: float,
        unit: str = "runs",
        *,
        enabled: bool = True,
        stream: TextIO | None = None,
        interval: float = 5.0,
        label: str = "",
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.total = float(total)
        self.done = 0.0
        self.unit = unit
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.interval = float(interval)
        self.label = label
        self._clock = clock
        self._t0 = clock()
        try:
            self.tty = bool(self.stream.isatty())
        except (AttributeError, ValueError):
            self.tty = False
        self._last_draw = -math.inf
        self._lines = 0
        self._closed = False

    # --- counting --------------------------------------------------------------------------------

    def add_total(self, n: float) -> None:
        """Announce ``n`` more units of work."""
        self.total += n
        self._maybe_draw()

    def advance(self, n: float = 1.0) -> None:
        """Mark ``n`` more units finished."""
        self.done += n
        self._maybe_draw()

    def update(self, done: float) -> None:
        """Set the finished amount (e.g. the simulated time reached)."""
        self.done = float(done)
        self._maybe_draw()

    # --- what is shown ---------------------------------------------------------------------------

    @property
    def elapsed(self) -> float:
        """Wall time since the start [s]."""
        return self._clock() - self._t0

    def remaining(self) -> float | None:
        """Estimated wall time left [s] from the rate so far; None until some work is done."""
        if self.done <= 0.0:
            return None
        return max(self.elapsed * (self.total - self.done) / self.done, 0.0)

    def _count(self, x: float) -> str:
        if self.unit.startswith("s "):  # simulated seconds
            return f"{x:.2f}"
        return f"{int(round(x))}"

    def text(self) -> str:
        """The status line: done/total unit, elapsed and the estimate."""
        left = self.remaining()
        if self.done >= self.total and self.total > 0:
            tail = "done"
        elif self._closed:  # closed before the end: a fall, an early verdict, an error
            tail = "ended"
        else:
            tail = "estimating" if left is None else f"~{format_seconds(left)} left"
        prefix = f"{self.label}: " if self.label else ""
        return (
            f"{prefix}{self._count(self.done)}/{self._count(self.total)} {self.unit}, "
            f"{format_seconds(self.elapsed)} elapsed, {tail}"
        )

    def bar(self, width: int = 30) -> str:
        frac = min(max(self.done / self.total, 0.0), 1.0) if self.total > 0 else 1.0
        n = int(width * frac)
        return f"[{'#' * n}{'.' * (width - n)}] {self.text()}"

    def _maybe_draw(self) -> None:
        if not self.enabled or self._closed:
            return
        now = self._clock()
        wait = self.REDRAW if self.tty else self.interval
        if now - self._last_draw < wait:
            return
        if not self.tty and self._lines == 0 and now - self._t0 < self.interval:
            return  # plain lines: the first one after one interval, not at the start
        self._last_draw = now
        self._write()

    def _write(self) -> None:
        if self.tty:
            self.stream.write("\r\033[K" + self.bar())
        else:
            self.stream.write(self.text() + "\n")
        self._lines += 1
        self.stream.flush()

    def draw(self) -> None:
        """Draw now (whatever the interval)."""
        if self.enabled and not self._closed:
            self._last_draw = self._clock()
            self._write()

    def close(self) -> None:
        """End the display: the bar's final state and a newline on a terminal; a last line
        otherwise when any line was written before (a short job stays silent)."""
        if not self.enabled or self._closed:
            self._closed = True
            return
        self._closed = True
        if self.tty:
            self._write()
            self.stream.write("\n")
            self.stream.flush()
        elif self._lines:
            self._write()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
