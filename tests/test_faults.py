"""Faults (issue 18, items 7): nothing finished is lost.

- SIGTERM at any instant from the end of the simulation loop on: the run is kept, completed or
  ``-failed`` with all its ticks, never lost (the signal is sent from inside the process at the
  n-th Python call, for many n around the loop's end: no sleeps, no timing).
- ``kill -9`` mid-run: the rows streamed to disk are kept as an ``-incomplete`` run by the next
  command, identical to the rows of an uninterrupted run.
- ``kill -9`` while the products are written: no empty ``figures/``; what was not written says
  ``pending`` and ``voltarm figures`` / ``voltarm export`` write it.
- The partial-folder protocol: a clean-up racing live runs never takes their folder; two
  clean-ups racing for one orphan recover it once.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import CONFIGS, ROOT
from voltarm.cli import main
from voltarm.config import load_config
from voltarm.experiment import Experiment
from voltarm.partials import claim, create, owner_alive, owner_text, place
from voltarm.runs import load_run, write_folder
from voltarm.sim import SimResult

SCARA = CONFIGS / "scara_sim1.yaml"
QUICK = ["--set", "monitor.check_path=false", "--set", "monitor.stability_check=off"]
SIGTERM_TRIALS = int(os.environ.get("VOLTARM_SIGTERM_TRIALS", "24"))


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT / "src")}


def _wait_for(found: Callable[[], Any], proc: subprocess.Popen[str], limit_s: float = 120) -> Any:
    """Poll until ``found()`` is truthy (the child still running); return it."""
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        value = found()
        if value:
            return value
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("the child never got there")


def _folders(out: Path) -> list[Path]:
    return sorted(p for p in out.iterdir() if not p.name.startswith("."))


# --- SIGTERM around the end of the loop ---------------------------------------------------------


class _Calls:
    """A profile function that counts the main thread's Python calls from the loop's end (the
    first call of simulate's ``keep``) and, in a trial, sends SIGTERM to this process at call
    number ``at`` from there (never once main restores the signal handlers)."""

    def __init__(self, at: int | None = None) -> None:
        self.at, self.n = at, 0
        self.names: list[str] | None = [] if at is None else None
        self.started = self.sent = False

    def __call__(self, frame: Any, event: str, arg: Any) -> None:
        if event != "call":
            return
        name = frame.f_code.co_name
        self.started = self.started or name == "keep"
        if not self.started:
            return
        self.n += 1
        if self.names is not None:
            self.names.append(name)
        elif name == "restore":  # main restores the handlers: too late to send
            sys.setprofile(None)
        elif self.n == self.at:
            sys.setprofile(None)
            self.sent = True
            os.kill(os.getpid(), signal.SIGTERM)


def _profiled_run(out: Path, calls: _Calls, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    args = ["run", str(SCARA), "--out", str(out), "--quiet", "--no-figures", "--no-playback",
            "--set", "duration=0.03", *QUICK]  # fmt: skip
    sys.setprofile(calls)
    try:
        rc = main(args)
    finally:
        sys.setprofile(None)
    return rc, capsys.readouterr().err


# a signal that lands in a finalizer (tqdm's __del__ at a garbage collection) is dropped by
# Python ("Exception ignored"): that run goes on and completes, which the test accepts
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_sigterm_at_any_instant_after_the_loop_keeps_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _profiled_run(tmp_path / "warm", _Calls(), capsys)  # imports and caches, once
    probe = _Calls()
    rc, err = _profiled_run(tmp_path / "probe", probe, capsys)
    assert rc == 0, err
    names = probe.names
    assert names is not None
    # the loop's end: simulate keeps the last segment's rows (call 1); the end of the window:
    # main restores the signal handlers (a SIGTERM after that would end this test process)
    first = 0
    placed = len(names) - 1 - names[::-1].index("place")
    last = len(names) - 1 - names[::-1].index("restore")
    assert first < placed < last
    trials = sorted(
        {
            *range(first, first + 12),
            *np.linspace(first, last - 1, SIGTERM_TRIALS).astype(int).tolist(),
        }
    )
    outcomes, sent = set(), 0
    for i, at in enumerate(trials):
        out = tmp_path / f"t{i}"
        calls = _Calls(at + 1)
        rc, err = _profiled_run(out, calls, capsys)
        sent += calls.sent  # (the count of calls varies by a few from run to run)
        assert rc in (0, 130), err
        assert "Traceback" not in err
        (folder,) = _folders(out)  # never lost
        assert not list(out.glob(".*")), "a partial folder was left"
        result, summary = load_run(folder)
        assert summary["steps"] == 30 and len(result) == 30, (at, summary)
        if folder.name.endswith("-failed"):
            assert summary["status"] == "failed" and "interrupted" in summary["error"]
        else:
            assert summary["status"] == "completed"
        assert (rc == 130) == ("interrupted" in err)
        outcomes.add((folder.name.endswith("-failed"), rc))
    # the trials reach every outcome: interrupted in the loop, held until the record is in
    # place, and after it
    assert sent >= 0.7 * len(trials)
    assert (True, 130) in outcomes and (False, 130) in outcomes


def test_a_second_ctrl_c_waits_for_the_first_ones_record(tmp_path: Path) -> None:
    from voltarm import interrupts

    restore = interrupts.install()
    try:
        caught = []
        with pytest.raises(KeyboardInterrupt), interrupts.guarded() as guard:
            try:
                os.kill(os.getpid(), signal.SIGTERM)  # the first: raised at once
                time.sleep(0)
            except KeyboardInterrupt:
                caught.append("first")
            os.kill(os.getpid(), signal.SIGINT)  # the second: held while the record is written
            for _ in range(1000):
                time.sleep(0)
            caught.append("record written")
            guard.hold()
        assert caught == ["first", "record written"]
    finally:
        restore()


# --- kill -9 mid-run ---------------------------------------------------------------------------


@pytest.mark.slow
def test_kill_9_mid_run_keeps_the_streamed_rows(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "runs"
    proc = subprocess.Popen(
        [sys.executable, "-m", "voltarm.cli", "run", str(SCARA), "--out", str(out), "--quiet",
         "--no-figures", "--no-playback", "--set", "duration=600",
         "--set", "outputs.record_every=4", *QUICK],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_env(),
    )  # fmt: skip
    try:

        def streamed() -> int:
            marks = list(out.glob(".*.partial/stream/progress.json")) if out.is_dir() else []
            return json.loads(marks[0].read_text())["rows"] if marks else 0

        _wait_for(streamed, proc)
    finally:
        proc.kill()  # SIGKILL: nothing of voltarm runs
        proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    (partial,) = out.glob(".*.partial")
    rows = json.loads((partial / "stream" / "progress.json").read_text())["rows"]
    assert main(["recover", str(out)]) == 0
    (folder,) = _folders(out)
    assert folder.name.endswith("-incomplete") and str(folder) in capsys.readouterr().out
    assert not list(out.glob(".*"))
    result, summary = load_run(folder)
    assert summary["status"] == "incomplete" and len(result) == rows
    assert summary["steps"] == (rows - 1) * 4 + 1 and "killed" in summary["reason"]
    assert "products" not in summary  # --no-figures --no-playback: none wanted
    assert (folder / "config.yaml").is_file() and (folder / "robot" / "motors.yaml").is_file()
    # the rows kept are those of the same run not interrupted
    exp = Experiment.build(load_config(SCARA, [f"duration={(rows * 4) * 0.001:.3f}",
                                               "outputs.record_every=4"]))  # fmt: skip
    whole = exp.run()
    assert len(whole) == rows
    for name in ("q", "qd", "I", "v", "X_d"):
        np.testing.assert_array_equal(result[name], whole[name])
    # its products can be written from it
    assert main(["figures", str(folder)]) == 0
    assert len(list((folder / "figures").glob("*.png"))) >= 4
    assert load_run(folder)[1]["products"]["figures"] == "written"


@pytest.mark.slow
def test_kill_9_while_products_are_written_leaves_them_pending(tmp_path: Path) -> None:
    out = tmp_path / "runs"
    proc = subprocess.Popen(
        [sys.executable, "-m", "voltarm.cli", "run", str(SCARA), "--out", str(out), "--quiet",
         "--set", "duration=0.5", *QUICK],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_env(),
    )  # fmt: skip
    try:
        _wait_for(lambda: out.is_dir() and [p for p in _folders(out)
                                            if (p / "summary.json").is_file()], proc)  # fmt: skip
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    (folder,) = _folders(out)
    _, summary = load_run(folder)
    states = summary["products"]
    assert set(states) == {"figures", "playback.html"}
    for name, state in states.items():
        assert state in ("pending", "written")
        assert (folder / name).exists() == (state == "written"), (name, state)
    if (folder / "figures").exists():
        assert len(list((folder / "figures").iterdir())) == 9
    assert main(["figures", str(folder)]) == 0
    assert main(["export", str(folder), "--html", str(folder / "playback.html")]) == 0
    states = load_run(folder)[1]["products"]
    assert states == {"figures": "written", "playback.html": "written"}
    assert len(list((folder / "figures").iterdir())) == 9
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]


@pytest.mark.slow
def test_figures_command_writes_the_figures_of_a_run_without(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "runs"
    assert main(["run", str(SCARA), "--out", str(out), "--quiet", "--no-figures",
                 "--no-playback", "--set", "duration=0.2", *QUICK]) == 0  # fmt: skip
    (folder,) = _folders(out)
    assert not (folder / "figures").exists() and "products" not in load_run(folder)[1]
    assert main(["figures", str(folder)]) == 0
    assert "wrote 9 figures (png)" in capsys.readouterr().out
    assert load_run(folder)[1]["products"] == {"figures": "written"}
    before = {p.name: p.stat().st_size for p in (folder / "figures").iterdir()}
    assert main(["figures", str(folder)]) == 0  # again: replaced whole
    assert {p.name for p in (folder / "figures").iterdir()} == set(before)
    assert main(["figures", str(tmp_path)]) == 2
    assert "not a voltarm run folder" in capsys.readouterr().err


# --- the partial-folder protocol ---------------------------------------------------------------

_CLEANER = textwrap.dedent(
    """
    import sys, pathlib
    from voltarm.runs import clean_stale_partials
    parent, stop = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    taken, rounds = [], 0
    print("ready", flush=True)
    while not stop.exists():
        taken += clean_stale_partials(parent)
        rounds += 1
    print(rounds, len(taken), flush=True)
    """
)


@pytest.mark.slow
def test_a_clean_up_racing_live_runs_never_takes_their_folder(tmp_path: Path) -> None:
    parent = tmp_path / "runs"
    parent.mkdir()
    stop = tmp_path / "stop"
    cleaners = [subprocess.Popen([sys.executable, "-c", _CLEANER, str(parent), str(stop)],
                                 stdout=subprocess.PIPE, text=True, env=_env())]  # fmt: skip
    for c in cleaners:
        assert c.stdout is not None and c.stdout.readline().strip() == "ready"

    def fill(folder: Path) -> None:
        (folder / "data").write_text(folder.name)
        for _ in range(20):  # give the clean-ups time to look at it while it is live
            os.sched_yield()

    placed = [write_folder(parent, "race", fill, stamp=False) for _ in range(80)]
    stop.touch()
    reports = [c.communicate(timeout=60)[0].split() for c in cleaners]
    assert all(int(rounds) > 0 and int(taken) == 0 for rounds, taken in reports), reports
    assert len(set(placed)) == 80
    assert all((p / "data").is_file() and not (p / ".owner").exists() for p in placed)
    assert not list(parent.glob(".*"))


_ORPHAN = textwrap.dedent(
    """
    import os, sys, pathlib
    from voltarm.partials import create
    p = create(pathlib.Path(sys.argv[1]), "orphan")
    (p.path / "results.npz").write_bytes(b"x")
    print(p.path, flush=True)
    os._exit(0)  # no clean-up of its own: as if killed
    """
)


@pytest.mark.slow
def test_two_clean_ups_recover_one_orphan_once(tmp_path: Path) -> None:
    parent = tmp_path / "runs"
    parent.mkdir()
    made = subprocess.run([sys.executable, "-c", _ORPHAN, str(parent)], capture_output=True,
                          text=True, env=_env(), check=True)  # fmt: skip
    orphan = Path(made.stdout.strip())
    assert orphan.is_dir() and (orphan / ".owner").is_file()
    # a live folder, and one without an owner marker: both left alone
    live = create(parent, "live")
    foreign = parent / ".foreign.abc.partial"
    foreign.mkdir()
    script = "import sys, pathlib; from voltarm.runs import clean_stale_partials as c; " \
             "print(len(c(pathlib.Path(sys.argv[1]))))"  # fmt: skip
    procs = [subprocess.Popen([sys.executable, "-c", script, str(parent)], stdout=subprocess.PIPE,
                              text=True, env=_env()) for _ in range(3)]  # fmt: skip
    counts = [int(p.communicate(timeout=60)[0]) for p in procs]
    assert sorted(counts) == [0, 0, 1]
    assert not orphan.exists() and live.path.is_dir() and foreign.is_dir()
    assert _folders(parent) == []  # its record was not whole and no row was streamed: removed
    live.discard()


def test_owner_marker_tells_a_reused_pid_from_its_owner(tmp_path: Path) -> None:
    mine = owner_text()
    assert owner_alive(mine)
    pid, start, host = mine.split()
    if start != "-":
        assert not owner_alive(f"{pid} {int(start) + 1} {host}")  # same pid, a later process
    assert owner_alive(f"{pid} {start} another-host")  # another machine's: never judged dead
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    assert not owner_alive(f"{dead.pid} - {host}")
    assert owner_alive("garbage")
    # a folder being placed moves with its owner: the clean-up never sees it without one
    p = create(tmp_path, "x")
    assert claim(p.path) is None  # live: its lock is held
    final = place(p, tmp_path, "x_final")
    assert final.is_dir() and not (final / ".owner").exists() and p.fd == -1


def test_an_interrupted_stream_keeps_committed_rows_only(tmp_path: Path) -> None:
    """Rows given to the stream but not yet written are not claimed: the rows on disk are
    exactly those ``progress.json`` counts, and they read back bit for bit."""
    from voltarm.sim.stream import SegmentStream, read_stream

    exp = Experiment.build(load_config(SCARA, ["duration=0.5"]))
    stream = SegmentStream(tmp_path, {"name": "x"}, flush_every_s=0.0, max_cost_ratio=0.0)
    whole = exp.run(on_segment=stream, segment_ticks=120)
    assert stream.writes == 4 and stream.rows_written == 480  # the last segment is not written
    kept = read_stream(tmp_path)
    assert isinstance(kept, SimResult) and len(kept) == 480
    assert kept.meta["status"] == "incomplete" and kept.meta["ticks"] == 480
    for name in whole.signals:
        np.testing.assert_array_equal(kept[name], whole[name][:480])
    np.testing.assert_array_equal(kept.t, whole.t[:480])
