"""The one progress display: a bar on a terminal, plain lines every few seconds otherwise, an
estimate from finished work ("estimating" before any), counts of what was asked for."""

from __future__ import annotations

import io

from lipwalk_drake.progress import Progress, format_seconds


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_pipe_gets_a_plain_line_every_interval_and_no_bar():
    clock, out = Clock(), io.StringIO()
    bar = Progress(4, "cells", stream=out, interval=5.0, clock=clock, label="sweep")
    clock.t = 1.0
    bar.advance()  # before the first interval: nothing yet
    assert out.getvalue() == ""
    clock.t = 6.0
    bar.advance()
    clock.t = 7.0
    bar.advance()  # within the interval of the last line: nothing
    clock.t = 12.0
    bar.advance()
    bar.close()
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue() and "[" not in out.getvalue()
    assert lines[0] == "sweep: 2/4 cells, 6 s elapsed, ~6 s left"
    assert lines[1] == "sweep: 4/4 cells, 12 s elapsed, done"
    assert lines[-1] == lines[1]  # close repeats the final state once a line was written


def test_the_estimate_comes_from_finished_work_and_never_reads_nan():
    clock = Clock()
    bar = Progress(10, "runs", stream=io.StringIO(), clock=clock)
    clock.t = 3.0
    assert bar.remaining() is None and "estimating" in bar.text() and "nan" not in bar.text()
    bar.advance(2)
    clock.t = 4.0
    assert bar.remaining() == 16.0  # 4 s for 2 of 10: 16 s for the other 8
    assert "~16 s left" in bar.text()


def test_a_terminal_gets_a_bar_redrawn_in_place():
    clock, out = Clock(), Tty()
    bar = Progress(2.0, "s simulated", stream=out, clock=clock)
    clock.t = 0.5
    bar.update(1.0)
    clock.t = 1.0
    bar.update(2.0)
    bar.close()
    text = out.getvalue()
    assert text.count("\r") >= 2 and text.endswith("\n")
    assert "[###############...............] 1.00/2.00 s simulated" in text
    assert "2.00/2.00 s simulated" in text


def test_work_that_ends_early_says_so_instead_of_an_estimate():
    clock, out = Clock(), Tty()
    bar = Progress(8.0, "s simulated", stream=out, clock=clock)
    clock.t = 2.0
    bar.update(2.3)  # e.g. the robot fell at 2.3 s
    bar.close()
    last = out.getvalue().rstrip("\n").split("\r")[-1]
    assert last.endswith("2.30/8.00 s simulated, 2 s elapsed, ended") and "left" not in last


def test_quiet_and_short_jobs_write_nothing():
    out = io.StringIO()
    bar = Progress(3, "cases", stream=out, enabled=False)
    bar.advance(3)
    bar.close()
    quick = Progress(3, "cases", stream=out, interval=5.0, clock=Clock())
    quick.advance(3)
    quick.close()
    assert out.getvalue() == ""


def test_format_seconds():
    assert format_seconds(42.4) == "42 s"
    assert format_seconds(185) == "3 min 05 s"
    assert format_seconds(3720) == "1 h 02 min"
