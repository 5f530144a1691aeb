"""The harness of the shape fuzzer (``tests/test_fuzz_shapes.py``, ``tests/test_fuzz_damage.py``):
the work folder, a case in a forked child with a hard time limit, and the contract every case
keeps.

The work folder (:func:`workspace`, the session fixture ``fuzz_ws``) is ``<base>/work`` holding only
``in/`` (the inputs), ``out/`` (``--out``, with an earlier run folder that must stay
byte-identical) and ``cache/`` (the URDF cache the children use); beside it, outside the work
folder, ``<base>/decoy`` holds the files the fuzzer's links point to: nothing may write there.

Environment:

- ``VOLTARM_FUZZ_SHAPES``: examples per family (default 4);
- ``VOLTARM_FUZZ_CASE_LIMIT``: seconds a case may take (default 20: a hang is a failure);
- ``VOLTARM_FUZZ_REPORT=FILE``: every case is recorded as a line of JSON in FILE (its family,
  command, shape labels and, for a violation, what broke), and a violation lets the run go on;
  ``python bench/fuzz_report.py FILE`` summarises it;
- ``VOLTARM_FUZZ_BROWSER``: at most this many pages holding a payload are opened in headless
  Chromium per session to see that no script of theirs runs (default 3; 0: none).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import signal
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, Phase, settings

from conftest import CONFIGS, SCARA_MOTORS, SCARA_URDF
from fuzz_shapes import PAYLOAD_TRACE, RAW_MARKUP, XSS
from voltarm.cli import main

EXAMPLES = int(os.environ.get("VOLTARM_FUZZ_SHAPES", "4"))
LIMIT_S = float(os.environ.get("VOLTARM_FUZZ_CASE_LIMIT", "20"))
REPORT = os.environ.get("VOLTARM_FUZZ_REPORT")
BROWSER_PAGES = int(os.environ.get("VOLTARM_FUZZ_BROWSER", "3"))

FUZZ = settings(
    max_examples=EXAMPLES, deadline=None, database=None,
    phases=[Phase.explicit, Phase.generate],  # no shrinking: a case is reported as drawn
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                           HealthCheck.data_too_large],
)  # fmt: skip


# --- the workspace ----------------------------------------------------------------------------


def base_config(**outputs: Any) -> dict[str, Any]:
    """The SCARA of Simulation 1 for 50 ms, without products unless asked."""
    raw = yaml.safe_load((CONFIGS / "scara_sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(SCARA_URDF)
    raw["motors"] = str(SCARA_MOTORS)
    raw["duration"] = 0.05
    raw["monitor"] = {"path_samples": 20}
    raw["outputs"] = {"figures": False, "playback": False, **outputs}
    return raw


SPECS = {
    "compare": {"name": "cmp", "scenarios": {"s": {"config": "exp.yaml",
                                                   "set": {"duration": 0.02}}},
                "variants": {"paper": {}, "pd": {"controller": {"type": "task_pd"}}}},
    "sweep": {"name": "sw", "config": "exp.yaml", "common": {"duration": 0.02},
              "grid": {"controller.alpha": [0.0, 0.1]}},
}  # fmt: skip


def _inputs() -> dict[str, str]:
    return {"exp.yaml": yaml.safe_dump(base_config()), "motors.yaml": SCARA_MOTORS.read_text(),
            "scenarios.yaml": yaml.safe_dump({"heavy": {"uncertainty.payload_mass": 1.0}}),
            "play.yaml": yaml.safe_dump(base_config(playback=True)),
            **{f"{k}.yaml": yaml.safe_dump(v) for k, v in SPECS.items()}}  # fmt: skip


def workspace(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """The work folder, an earlier run (with its playback page) and a one-worker Dask cluster
    (the ``fuzz_ws`` fixture of ``tests/conftest.py``, once per session); everything loaded
    and compiled once in this process, which the cases are forked from."""
    from voltarm.studies.cluster import local_cluster

    base = tmp_path_factory.mktemp("shapes")
    root = base / "work"
    for sub in ("in", "out", "cache"):
        (root / sub).mkdir(parents=True)
    _decoys(base)
    inputs = _inputs()
    for name, text in inputs.items():
        (root / "in" / name).write_text(text)
    old = os.environ.get("VOLTARM_URDF_CACHE")
    os.environ["VOLTARM_URDF_CACHE"] = str(root / "cache")  # this run's and the workers'
    try:
        assert main(["run", str(root / "in" / "play.yaml"), "--out", str(root / "out"),
                     "--quiet"]) == 0  # fmt: skip
        (made,) = (root / "out").iterdir()
        made.rename(root / "out" / "earlier")
        shutil.copytree(root / "out" / "earlier", base / "template")
        (entry,) = (root / "cache").glob("*.json")  # the SCARA's true cache entry
        # The compare spec's baseline law compiled here too, once, so that no case forked from
        # this process spends its time limit compiling it (a hang is a failure).
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["compare", str(root / "in" / "compare.yaml"), "--out",
                         str(base / "warm")]) == 0  # fmt: skip
        remove(base / "warm")
        cluster = local_cluster(1)  # voltarm's: loopback, quiet
    finally:
        os.environ.pop("VOLTARM_URDF_CACHE") if old is None else \
            os.environ.__setitem__("VOLTARM_URDF_CACHE", old)  # fmt: skip
    with cluster:
        yield {"root": root, "base": base, "inputs": inputs, "template": base / "template",
               "earlier": snapshot(root / "out" / "earlier"),
               "decoy": snapshot(base / "decoy"), "entry": entry.read_bytes(),
               "scheduler": cluster.scheduler_address, "pages": [0]}  # fmt: skip


def _decoys(base: Path) -> None:
    """The decoys the fuzzer's links point to, as new."""
    remove(base / "decoy")
    (base / "decoy" / "decoy_dir").mkdir(parents=True)
    (base / "decoy" / "decoy.txt").write_text("a decoy: nothing may write here\n")
    (base / "decoy" / "decoy_dir" / "x.txt").write_text("a decoy folder's file\n")


def reset(ws: dict[str, Any]) -> None:
    """Between cases: the inputs, ``--out`` and the decoys as the fixture made them, the cache a
    folder."""
    root: Path = ws["root"]
    _decoys(ws["base"])
    for p in [root, *root.rglob("*")]:  # a case may have made something unreadable
        with contextlib.suppress(OSError):
            if not p.is_symlink():
                p.chmod(0o755 if p.is_dir() else 0o644)
    for p in root.iterdir():
        if p.name not in ("in", "out", "cache"):
            remove(p)
    for p in (root / "out").iterdir():
        if p.name != "earlier":
            remove(p)
    remove(root / "in")
    (root / "in").mkdir()
    if not (root / "cache").is_dir() or (root / "cache").is_symlink():
        remove(root / "cache")
        (root / "cache").mkdir()
    for name, text in ws["inputs"].items():
        (root / "in" / name).write_text(text)


def remove(path: Path) -> None:
    """Remove a file, a link (never what it points to) or a folder."""
    if path.is_symlink() or not path.is_dir():
        path.unlink(missing_ok=True)
    else:
        shutil.rmtree(path, ignore_errors=True)


def snapshot(folder: Path) -> dict[str, str]:
    """``{relative path: sha256}`` of the files in ``folder`` (links not followed, their
    targets named)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_symlink():
            out[str(p.relative_to(folder))] = f"-> {os.readlink(p)}"
        elif p.is_file():
            try:
                out[str(p.relative_to(folder))] = hashlib.sha256(p.read_bytes()).hexdigest()
            except OSError as exc:
                out[str(p.relative_to(folder))] = f"unreadable: {exc.errno}"
    return out


# --- the harness: a forked child per case ---------------------------------------------------


@dataclass
class Outcome:
    """What a case did."""

    rc: int | None  # None: killed at the time limit; < 0: died of that signal
    out: str
    err: str
    seconds: float


def run_case(args: list[str], root: Path, env: dict[str, str] | None = None) -> Outcome:
    """``voltarm ARGS`` in a child forked from this process, in ``root``, within the limit."""
    out_path, err_path = root.parent / "case.out", root.parent / "case.err"
    start = time.monotonic()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        child_rc = 97
        try:
            os.chdir(root)
            os.environ.update({"VOLTARM_URDF_CACHE": str(root / "cache"), **(env or {})})
            fds = [os.open(p, os.O_WRONLY | os.O_CREAT | os.O_TRUNC) for p in (out_path, err_path)]
            os.dup2(fds[0], 1)
            os.dup2(fds[1], 2)
            sys.stdout = open(1, "w", closefd=False)  # noqa: SIM115 (pytest's capture, replaced)
            sys.stderr = open(2, "w", closefd=False)  # noqa: SIM115
            signal.signal(signal.SIGINT, signal.default_int_handler)
            import faulthandler

            faulthandler.disable()  # pytest's writes to the test's own stderr: the crash is ours
            try:
                child_rc = main(args)
            except SystemExit as exc:
                child_rc = int(exc.code) if isinstance(exc.code, int) else 2
            except BaseException:
                import traceback

                traceback.print_exc()
                child_rc = 98
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(child_rc)
    deadline = start + LIMIT_S
    rc: int | None = None
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            rc = os.waitstatus_to_exitcode(status)
            break
        if time.monotonic() > deadline:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            break
        time.sleep(0.005)
    read = lambda p: p.read_text(errors="replace") if p.exists() else ""  # noqa: E731
    return Outcome(rc, read(out_path), read(err_path), time.monotonic() - start)


def _script_ran(page: Path, ws: dict[str, Any]) -> bool:
    """Whether a page holding a payload runs its script in Chromium (at most
    :data:`BROWSER_PAGES` pages a session are opened)."""
    if ws["pages"][0] >= BROWSER_PAGES or shutil.which("chromium") is None:
        return False
    import browser

    ws["pages"][0] += 1
    return XSS in browser.dump_dom(page, 1500)


def problems(ws: dict[str, Any], outcome: Outcome, unchanged: dict[Path, dict[str, str]]
              ) -> list[str]:  # fmt: skip
    """What a case broke of the contract (nothing: ``[]``)."""
    root: Path = ws["root"]
    err_lines = [line for line in outcome.err.splitlines() if line.strip()]
    found: list[str] = []
    if outcome.rc is None:
        found.append(f"hang: killed after {LIMIT_S:g} s")
    elif outcome.rc < 0:
        found.append(f"crash: signal {-outcome.rc}")
    elif outcome.rc not in (0, 2, 3):
        found.append(f"exit status {outcome.rc}")
    if "Traceback" in outcome.err:
        found.append("traceback")
    if len(err_lines) > 4:
        found.append(f"{len(err_lines)} lines on stderr")
    extra = sorted({p.name for p in root.iterdir()} - {"in", "out", "cache"})
    if extra:
        found.append(f"wrote outside --out: {extra}")
    if snapshot(ws["base"] / "decoy") != ws["decoy"]:
        found.append("wrote through a link, outside the work folder")
    if snapshot(root / "out" / "earlier") != ws["earlier"]:
        found.append("an earlier run folder changed")
    for folder, before in unchanged.items():
        if snapshot(folder) != before:
            found.append(f"{folder.name} changed")
    for page in (root / "out").rglob("*.htm*"):
        if page.is_file() and not page.is_symlink():
            text = page.read_text(errors="replace")
            if any(m in text for m in RAW_MARKUP):
                found.append(f"hostile markup unescaped in {page.name}")
            elif PAYLOAD_TRACE in text and _script_ran(page, ws):
                found.append(f"a hostile script ran in {page.name}")
    return found


def check(ws: dict[str, Any], family: str, command: str, labels: list[str],
          case: dict[str, Any], outcome: Outcome,
          unchanged: dict[Path, dict[str, str]] | None = None) -> None:  # fmt: skip
    """The contract; a violation fails the case (or, with ``VOLTARM_FUZZ_REPORT``, is
    recorded there). ``unchanged``: folders that must stay as their snapshot."""
    opened = ws["pages"][0]
    found = problems(ws, outcome, unchanged or {})
    err_lines = [line for line in outcome.err.splitlines() if line.strip()]
    record: dict[str, Any] = {"family": family, "command": command, "labels": labels,
                              "rc": outcome.rc, "seconds": round(outcome.seconds, 2),
                              "stderr_last": err_lines[-1][:300] if err_lines else "",
                              "pages_opened": ws["pages"][0] - opened}  # fmt: skip
    if found:
        record |= {**{k: str(v)[:300] for k, v in case.items()}, "problems": found}
    if REPORT:
        with open(REPORT, "a") as fh:
            fh.write(json.dumps(record) + "\n")
        return
    if found:
        raise AssertionError(json.dumps(record, indent=1) + "\n" + outcome.err[-3000:])
