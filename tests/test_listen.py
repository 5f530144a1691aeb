"""Nothing listens beyond the machine (issue 18, item 2).

``voltarm play``, ``voltarm run --live``, ``voltarm sweep`` and ``voltarm tune`` run as real
commands; while they run, every listening TCP socket of the command and of all its descendant
processes (the meshcat server, the Dask scheduler, nannies and workers) is read from
``/proc/<pid>/fd`` and ``/proc/net/tcp`` / ``tcp6``, and each must be on a loopback address.
"""

from __future__ import annotations

import ipaddress
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from conftest import CONFIGS, ROOT
from voltarm.errors import ConfigError
from voltarm.listen import check_host

SCARA = CONFIGS / "scara_sim1.yaml"
pytestmark = pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc")


def _address(hex_host: str) -> ipaddress.IPv4Address | ipaddress.IPv6Address:
    raw = bytes.fromhex(hex_host)  # the kernel's words, each in host (little-endian) order
    words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
    return ipaddress.ip_address(words)


def _loopback(address: ipaddress.IPv4Address | ipaddress.IPv6Address) -> bool:
    mapped = getattr(address, "ipv4_mapped", None)
    return (mapped or address).is_loopback


def _tree(root: int) -> set[int]:
    """``root`` and every process descended from it."""
    parent: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parent[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    tree, grew = {root}, True
    while grew:
        more = {pid for pid, ppid in parent.items() if ppid in tree} - tree
        tree |= more
        grew = bool(more)
    return tree


def _listening(pids: set[int]) -> set[tuple[str, int]]:
    """(address, port) of every listening TCP socket the processes hold."""
    inodes: set[str] = set()
    for pid in pids:
        try:
            fds = list(Path(f"/proc/{pid}/fd").iterdir())
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state == "0A" and inode in inodes:
                host, port = local.rsplit(":", 1)
                found.add((str(_address(host)), int(port, 16)))
    return found


def _watch(args: list[str], enough: int | None = None, timeout: float = 120.0
           ) -> set[tuple[str, int]]:  # fmt: skip
    """Run ``voltarm ARGS``, collecting its tree's listening sockets until it ends, or until
    ``enough`` were seen (then it is stopped with SIGTERM)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.Popen([sys.executable, "-m", "voltarm.cli", *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    seen: set[tuple[str, int]] = set()
    deadline = time.monotonic() + timeout
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            seen |= _listening(_tree(proc.pid))
            if enough is not None and len(seen) >= enough:
                time.sleep(0.5)  # and a moment more, for the last ones to start
                seen |= _listening(_tree(proc.pid))
                break
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            _, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    assert "Traceback" not in err, err
    assert enough is not None or proc.returncode == 0, err
    return seen


def _assert_loopback_only(seen: set[tuple[str, int]], at_least: int) -> None:
    assert len(seen) >= at_least, f"saw only {seen}"
    outside = [s for s in seen if not _loopback(ipaddress.ip_address(s[0]))]
    assert not outside, f"listening beyond the machine: {outside} (all: {seen})"


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs")
    res = subprocess.run(
        [sys.executable, "-m", "voltarm.cli", "run", str(SCARA), "--out", str(out), "--quiet",
         "--no-figures", "--no-playback", "--set", "duration=0.5"],
        capture_output=True, text=True, timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    (folder,) = out.iterdir()
    return folder


@pytest.mark.slow
def test_play_listens_on_loopback_only(run_folder: Path) -> None:
    seen = _watch(["play", str(run_folder), "--loops", "0"], enough=2)  # web page, commands
    _assert_loopback_only(seen, 2)


@pytest.mark.slow
def test_run_live_listens_on_loopback_only(tmp_path: Path) -> None:
    seen = _watch(["run", str(SCARA), "--live", "--out", str(tmp_path), "--quiet",
                   "--no-figures", "--no-playback", "--set", "duration=30"], enough=2)  # fmt: skip
    _assert_loopback_only(seen, 2)


@pytest.mark.slow
def test_sweep_listens_on_loopback_only(tmp_path: Path) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({
        "name": "listen", "config": str(SCARA),
        "common": {"duration": 0.1, "outputs.figures": False, "outputs.playback": False},
        "grid": {"controller.alpha": [0.1]},
    }))  # fmt: skip
    seen = _watch(["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "1",
                   "--quiet"])  # fmt: skip
    _assert_loopback_only(seen, 3)  # the scheduler, the nanny, the worker


@pytest.mark.slow
def test_tune_listens_on_loopback_only(tmp_path: Path) -> None:
    seen = _watch(["tune", str(SCARA), "--trials", "1", "--workers", "1", "--quiet", "--out",
                   str(tmp_path), "--set", "duration=0.1"])  # fmt: skip
    _assert_loopback_only(seen, 3)  # the scheduler, the nanny, the worker


@pytest.mark.parametrize("host", ["0", "", "0x0", "0.0", "[::]", "::0", "0:0::0",
                                  "::ffff:0.0.0.0", "example.org"])  # fmt: skip
def test_a_wildcard_not_spelled_as_one_is_refused(host: str, run_folder: Path) -> None:
    with pytest.raises(ConfigError, match=r"every network interface|not an IP address"):
        check_host(host)
    from voltarm.cli import main

    assert main(["play", str(run_folder), "--host", host, "--loops", "1"]) == 2


def test_the_wildcard_literals_and_an_interface_address_warn() -> None:
    for host in ("0.0.0.0", "::"):
        spec = check_host(host)
        assert spec.bind == host and spec.shown == "127.0.0.1"
        assert "every network interface" in spec.warning
    assert "192.168.7.9" in check_host("192.168.7.9").warning
    for host in ("127.0.0.1", "localhost", "::1", "[::1]", "127.0.0.2"):
        assert check_host(host).warning == ""
