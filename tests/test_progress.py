"""Progress of the batch commands when stderr is not a terminal: plain lines, how often, what they say."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

from lcpersona.runner import Progress

ROOT = Path(__file__).resolve().parents[1]
DURATION = r"\d+ s|\d+\.\d min|\d+\.\d h"
LINE = re.compile(rf"^sweep: (\d+)/(\d+) samples \((\d+) %\), ({DURATION}) elapsed(?:, ~({DURATION}) left)?$")


class Clock:
    """A clock the test moves by hand [s]."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_lines_come_every_tenth_of_the_work_when_tasks_are_fast() -> None:
    clock, out = Clock(), io.StringIO()
    progress = Progress("sweep", "sample", 100, stream=out, clock=clock)
    progress(0, 100)
    for done in range(1, 101):
        clock.now += 0.5  # 10 tasks take 5 s: the tenth comes before the 10 s
        progress(done, 100)
    lines = out.getvalue().splitlines()
    assert len(lines) == 10
    assert lines[0] == "sweep: 10/100 samples (10 %), 5 s elapsed, ~45 s left"
    assert lines[4] == "sweep: 50/100 samples (50 %), 25 s elapsed, ~25 s left"
    assert lines[-1] == "sweep: 100/100 samples (100 %), 50 s elapsed"


def test_lines_come_every_ten_seconds_when_tasks_are_slow() -> None:
    clock, out = Clock(), io.StringIO()
    progress = Progress("stress", "run", 1000, stream=out, clock=clock)
    progress(0, 1000)
    for done in range(1, 31):
        clock.now += 3.0  # a line at the first task 10 s after the last line: every 4th task
        progress(done, 1000)
    lines = out.getvalue().splitlines()
    assert [line.split()[1] for line in lines] == ["4/1000", "8/1000", "12/1000", "16/1000", "20/1000", "24/1000",
                                                   "28/1000"]  # fmt: skip
    assert lines[0] == "stress: 4/1000 runs (0 %), 12 s elapsed, ~49.8 min left"
    assert lines[-1] == "stress: 28/1000 runs (3 %), 1.4 min elapsed, ~48.6 min left"


def test_a_resumed_run_says_what_it_holds_and_estimates_from_the_new_tasks_only() -> None:
    clock, out = Clock(), io.StringIO()
    progress = Progress("sweep", "sample", 465, stream=out, clock=clock)
    progress(120, 465)  # already stored
    clock.now += 186.0
    progress(213, 465)  # 93 new samples in 3.1 min: 2 s each
    lines = out.getvalue().splitlines()
    assert lines == [
        "sweep: 120/465 samples already done",
        "sweep: 213/465 samples (46 %), 3.1 min elapsed, ~8.4 min left",
    ]
    progress(464, 465)
    assert out.getvalue().splitlines()[-1].startswith("sweep: 464/465 samples (99 %), ")  # 100 % only at the end


def test_on_a_terminal_it_is_a_bar_and_no_lines() -> None:
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    out = Terminal()
    with Progress("sweep", "sample", 4, stream=out) as progress:
        for done in range(5):
            progress(done, 4)
    assert not progress.lines
    assert "4/4" in out.getvalue() and "\r" in out.getvalue() and "samples (" not in out.getvalue()


def test_a_sweep_with_stderr_piped_prints_one_line_per_tenth_and_the_last_without_time_left(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "LCPERSONA_CACHE": str(tmp_path / "cache")}
    res = subprocess.run(
        [sys.executable, "-m", "lcpersona", "sweep", "--n", "4", "--scenarios", "three_vehicle", "--workers", "1",
         "--out", str(tmp_path / "sweep"), "--json"],
        capture_output=True, text=True, timeout=300, check=False, env=env, cwd=tmp_path,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.startswith("sweep:")]
    matches = [LINE.match(line) for line in lines]
    assert all(matches), lines
    # 4 samples: each is a quarter of the work, so every one gets its line
    fields = [(int(m[1]), int(m[2]), int(m[3]), m[5] is not None) for m in matches if m]
    assert fields == [(1, 4, 25, True), (2, 4, 50, True), (3, 4, 75, True), (4, 4, 100, False)]
    assert "\r" not in res.stderr  # no bar
