"""Progress on a terminal is tqdm's bar; in a log it is whole lines, none for short work, and
never the bar's carriage-return frames (issue 20: a log kept the bar's last frame)."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest

from voltarm.progress import LineProgress, progress_bar


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_log_gets_lines_every_interval_and_a_last_one() -> None:
    log, clock = io.StringIO(), _Clock()
    bar = LineProgress(total=1000, desc="sim1", unit="tick", file=log, every=30.0, clock=clock)
    for second in range(1, 91):  # 90 s of work, 10 ticks a second
        clock.now = float(second)
        bar.update(10)
    bar.close()
    bar.close()  # a second close writes nothing more
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert lines == [
        "sim1: 300/1000 ticks (30 %), 30 s, about 70 s left",
        "sim1: 600/1000 ticks (60 %), 60 s, about 40 s left",
        "sim1: 900/1000 ticks (90 %), 90 s, about 10 s left",
        "sim1: 900/1000 ticks (90 %), 90 s, done",
    ]


def test_short_work_leaves_a_log_as_it_was() -> None:
    log, clock = io.StringIO(), _Clock()
    bar = progress_bar(total=100, desc="sim1", unit="tick", file=log, leave=False)
    assert isinstance(bar, LineProgress)
    bar._clock = clock
    for tick in range(100):
        clock.now = tick * 0.01
        bar.update(1)
    bar.close()
    assert log.getvalue() == ""


def test_a_terminal_gets_tqdms_bar() -> None:
    terminal = _Terminal()
    bar = progress_bar(total=10, desc="sim1", unit="tick", file=terminal, mininterval=0)
    bar.update(10)
    bar.close()
    assert type(bar).__module__.startswith("tqdm") and "\r" in terminal.getvalue()


@pytest.mark.slow
def test_a_run_logged_to_a_file_has_no_bar_frames(tmp_path: Path) -> None:
    import subprocess

    log = tmp_path / "run.log"
    with log.open("w") as stream:
        done = subprocess.run(
            [sys.executable, "-m", "voltarm.cli", "run", "configs/scara_sim1.yaml",
             "--set", "duration=0.2", "--no-figures", "--no-playback", "--out", str(tmp_path)],
            cwd=Path(__file__).resolve().parents[1], stdout=stream, stderr=subprocess.STDOUT,
            timeout=240,
        )  # fmt: skip
    text = log.read_text()
    assert done.returncode == 0, text
    assert "\r" not in text and "tick/s" not in text and "tracking_rms_m" in text
