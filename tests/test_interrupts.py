"""Interrupts and orphans: SIGTERM keeps the finished ticks in a ``-failed`` folder, Ctrl-C acts
within a tick whatever the substeps, and the meshcat server listens on 127.0.0.1 only, in its own
process group, and dies with its parent. The signal tests run the command in a child process."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cli_helpers import (
    SCARA,
)
from conftest import ROOT
from voltarm.config import load_config
from voltarm.errors import RunInterruptedError
from voltarm.experiment import Experiment
from voltarm.runs import load_run


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT / "src")}


@pytest.mark.slow
def test_sigterm_keeps_the_finished_ticks(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "voltarm.cli", "run", str(SCARA), "--out", str(tmp_path),
         "--no-figures", "--no-playback", "--set", "duration=600",
         "--set", "monitor.check_path=false", "--set", "monitor.stability_check=off"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
    )  # fmt: skip
    assert proc.stdout is not None
    proc.stdout.readline()  # the run's first line: the simulation starts
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    (folder,) = tmp_path.iterdir()
    assert folder.name.endswith("-failed")
    _result, summary = load_run(folder)
    assert summary["status"] == "failed" and 0 < summary["steps"] < 600_000
    assert not list(tmp_path.glob(".*.partial"))


def _interrupt(*_: object) -> None:
    raise KeyboardInterrupt


@pytest.mark.slow
def test_ctrl_c_acts_within_a_tick_whatever_the_substeps() -> None:
    """Ctrl-C in a run whose ticks each take 100 000 plant steps stops it at the end of the tick.

    The compiled loop is called for one tick at a time when a tick's steps exceed its chunk of
    work, so Python sees the interrupt within one tick. Measured in this process's CPU time (a
    profiling timer raises the KeyboardInterrupt after 1.5 s of it), so other work on the machine
    does not change what is measured.
    """
    from voltarm.sim.ticks import CHUNK_WORK

    sets = ["integration.substeps=100000", "monitor.check_path=false",
            "monitor.stability_check=off"]  # fmt: skip
    assert CHUNK_WORK // 100000 == 0  # one tick per call of the compiled loop
    short = Experiment.build(load_config(SCARA, [*sets, "duration=0.002"]))
    short.run()  # the kernels loaded
    start = time.process_time()
    short.run()
    tick = (time.process_time() - start) / 2  # CPU seconds per tick (and the run's overhead)
    exp = Experiment.build(load_config(SCARA, [*sets, "duration=20"]))
    previous = signal.signal(signal.SIGPROF, _interrupt)
    try:
        start = time.process_time()
        signal.setitimer(signal.ITIMER_PROF, 1.5)
        with pytest.raises(RunInterruptedError) as info:
            exp.run()
        took = time.process_time() - start
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, previous)
    assert took < 1.5 + 2 * tick + 0.25, (took, tick)
    assert info.value.result is not None
    assert 1 <= len(info.value.result) <= 1.5 / tick + 2, (len(info.value.result), tick)


def _listening(port: int) -> list[str]:
    """Local addresses listening on ``port`` (from /proc/net/tcp and tcp6)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            addr, state = fields[1], fields[3]
            host, hexport = addr.rsplit(":", 1)
            if state == "0A" and int(hexport, 16) == port:
                found.append(host)
    return found


def test_meshcat_server_on_localhost_in_its_own_group_and_dies_with_parent() -> None:
    script = (
        "import sys, time\n"
        "from voltarm.viz import start_server\n"
        "vis = start_server()\n"
        "print(vis.window.server_proc.pid, vis.url(), flush=True)\n"
        "time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                              env=_env())  # fmt: skip
    assert parent.stdout is not None
    pid_text, url = parent.stdout.readline().split()
    server = int(pid_text)
    try:
        port = int(re.search(r":(\d+)/", url).group(1))  # type: ignore[union-attr]
        hosts = _listening(port)
        assert hosts, f"nothing listens on {port}"
        assert all(h in ("0100007F",) for h in hosts), hosts  # 127.0.0.1 only, not 0.0.0.0/::
        assert os.getpgid(server) != os.getpgid(parent.pid)
        parent.kill()  # kill -9: the server must not be orphaned
        parent.wait()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                os.kill(server, 0)
            except ProcessLookupError:
                break
            # a zombie is gone too for our purpose
            stat = Path(f"/proc/{server}/stat")
            if stat.exists() and stat.read_text().split()[2] == "Z":
                break
            time.sleep(0.1)
        else:
            pytest.fail("the meshcat server outlived its parent")
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.kill(server, signal.SIGKILL)
