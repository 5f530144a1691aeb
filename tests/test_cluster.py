"""The local Dask cluster of ``sweep`` and ``tune`` prints nothing of its own and stops cleanly
(issue 18, items 10 and 13; leftovers of its fuzzing).

- ``voltarm tune`` stopped by SIGTERM while its local cluster starts, or while a trial runs on
  it, says ``voltarm: interrupted`` in one line and exits 130: no traceback of distributed's
  ``close_clusters`` at exit, no worker's heartbeat error, no process of it left.
- A ``voltarm sweep`` on a machine where port 8787 is taken (another Dask cluster, another
  study) prints no "Port 8787 is already in use" warning, and its workers print no log line or
  warning of the points they run (one of them going non-finite).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from conftest import CONFIGS, ROOT, SCARA_URDF

SCARA = CONFIGS / "scara_sim1.yaml"


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT / "src")}


def _children(pid: int) -> set[int]:
    """The processes descended from ``pid``."""
    parent: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parent[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    tree, grew = {pid}, True
    while grew:
        more = {p for p, pp in parent.items() if pp in tree} - tree
        tree |= more
        grew = bool(more)
    return tree - {pid}


def _alive(pids: set[int]) -> set[int]:
    out = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            out.add(pid)
    return out


def _tune(tmp_path: Path) -> subprocess.Popen[str]:
    config = yaml.safe_load(SCARA.read_text())
    config["robot"]["urdf"] = str(SCARA_URDF)
    config["motors"] = str(SCARA.parent.parent / "robots" / "scara" / "motors.yaml")
    config["duration"] = 2.0  # a trial of a few seconds: SIGTERM finds it running
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(config))
    return subprocess.Popen(
        [sys.executable, "-m", "voltarm.cli", "tune", str(tmp_path / "exp.yaml"), "--trials",
         "3", "--workers", "1", "--out", str(tmp_path / "out"), "--quiet"],
        env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def _when(found: Callable[[], object], proc: subprocess.Popen[str]) -> None:
    end = time.monotonic() + 180
    while time.monotonic() < end:
        if found():
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.01)
    raise AssertionError("the tune never got there")


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs Linux /proc")
@pytest.mark.parametrize("moment", ["cluster_starting", "trial_running"])
def test_sigterm_during_a_local_tune_is_one_line(tmp_path: Path, moment: str) -> None:
    proc = _tune(tmp_path)
    journal = tmp_path / "out" / "scara_sim1" / "study.journal"
    seen: set[int] = set()

    def started() -> bool:
        seen.update(_children(proc.pid))
        if moment == "cluster_starting":
            return bool(seen)  # the first process of the cluster is there
        return journal.is_file() and '"trial_id"' in journal.read_text(errors="replace")

    _when(started, proc)
    if moment == "trial_running":
        time.sleep(0.5)  # the trial's run under way on the worker
    seen.update(_children(proc.pid))
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    lines = [line for line in err.splitlines() if line.strip()]
    assert proc.returncode == 130, err
    assert "Traceback" not in err and lines == ["voltarm: interrupted"], err
    time.sleep(1.0)
    assert not _alive(seen), f"processes of the cluster left: {_alive(seen)}"


@pytest.mark.slow
def test_a_sweep_prints_nothing_of_dask_when_8787_is_taken(tmp_path: Path) -> None:
    spec = {"name": "sw", "config": str(SCARA), "common": {"duration": 0.2,
            "outputs.figures": False, "outputs.playback": False},
            "grid": {"disturbance": [[], [{"type": "noise", "amplitude": 1.0e99}]]}}  # fmt: skip
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump(spec))
    holder = socket.socket()
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        try:
            holder.bind(("127.0.0.1", 8787))
            holder.listen()
        except OSError:
            pass  # taken already: the same condition
        res = subprocess.run(
            [sys.executable, "-m", "voltarm.cli", "sweep", str(tmp_path / "sweep.yaml"),
             "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"],
            env=_env(), capture_output=True, text=True, timeout=300,
        )  # fmt: skip
    finally:
        holder.close()
    assert res.returncode == 0, res.stderr
    assert "1 completed, 0 diverged, 1 failed" in res.stdout, res.stdout
    assert res.stderr.strip() == "", res.stderr
