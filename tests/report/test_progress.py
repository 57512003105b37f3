"""Progress inside the report's long stages (issue 29): lines on a terminal, nothing otherwise."""

from __future__ import annotations

import io
import os
import sys

import pytest

from gesturedata.cli._report import bar_factory, wants_progress
from gesturedata.report.progress import LineProgress


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_line_progress_prints_at_most_one_line_per_interval_and_always_the_last() -> None:
    out, clock = io.StringIO(), _Clock()
    make = LineProgress(" (fold 2/4: test speaker_b)", every_s=5.0, stream=out, clock=clock)
    update = make("train gan", 0)
    for epoch in range(1, 81):  # 80 epochs, one a second
        clock.t = float(epoch)
        update(epoch, 80)
    lines = out.getvalue().splitlines()
    assert lines[0] == "[report]   train gan (fold 2/4: test speaker_b): 5/80"
    assert lines[-1] == "[report]   train gan (fold 2/4: test speaker_b): 80/80"
    assert len(lines) == 16  # every 5 s over 80 s, the last included
    # a task without a total says how far it got
    out2 = io.StringIO()
    LineProgress(stream=out2, every_s=0.0, clock=clock)("fits", 0)(3, 0)
    assert out2.getvalue() == "[report]   fits: 3\n"


def test_no_progress_off_a_terminal_or_when_quiet() -> None:
    # pytest captures stderr: not a terminal
    assert not sys.stderr.isatty()
    assert not wants_progress(False) and not wants_progress(True)
    assert bar_factory(False)("train gan", 80) is None


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal (os.openpty)")
def test_progress_on_a_terminal_unless_quiet(monkeypatch: pytest.MonkeyPatch) -> None:
    master, slave = os.openpty()
    try:
        with os.fdopen(slave, "w", closefd=False) as tty:
            monkeypatch.setattr(sys, "stderr", tty)
            assert wants_progress(False)
            assert not wants_progress(True)  # --quiet, --json
    finally:
        os.close(master)
        os.close(slave)
