"""The harness of ``tests/test_fuzz_shapes.py``: a case in a forked child with a hard time limit,
the contract every case keeps, and the appliers of the damage shapes to folders on disk."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fuzz_shapes import PAYLOADS, RAW_MARKUP, npz_bytes
from voltarm.cli import main

LIMIT_S = float(os.environ.get("VOLTARM_FUZZ_CASE_LIMIT", "20"))
REPORT = os.environ.get("VOLTARM_FUZZ_REPORT")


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
        rc = 97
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
                rc = main(args)
            except SystemExit as exc:
                rc = int(exc.code) if isinstance(exc.code, int) else 2
            except BaseException:
                import traceback

                traceback.print_exc()
                rc = 98
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(rc)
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


def _snapshot(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.is_symlink()}  # fmt: skip


def check(ws: dict[str, Any], family: str, case: dict[str, Any], outcome: Outcome) -> None:
    """The contract; a violation fails the case (or, with ``VOLTARM_FUZZ_REPORT``, is
    recorded there)."""
    root: Path = ws["root"]
    err_lines = [line for line in outcome.err.splitlines() if line.strip()]
    problems = []
    if outcome.rc is None:
        problems.append(f"hang: killed after {LIMIT_S:g} s")
    elif outcome.rc < 0:
        problems.append(f"crash: signal {-outcome.rc}")
    elif outcome.rc not in (0, 2, 3):
        problems.append(f"exit status {outcome.rc}")
    if "Traceback" in outcome.err:
        problems.append("traceback")
    if len(err_lines) > 4:
        problems.append(f"{len(err_lines)} lines on stderr")
    extra = sorted({p.name for p in root.iterdir()} - {"in", "out", "cache"})
    if extra:
        problems.append(f"wrote outside --out: {extra}")
    if _snapshot(root / "out" / "earlier") != ws["earlier"]:
        problems.append("an earlier run folder changed")
    for page in (root / "out").rglob("*.htm*"):
        if page.is_file() and not page.is_symlink():
            text = page.read_text(errors="replace")
            if any(m in text for m in RAW_MARKUP):
                problems.append(f"hostile markup unescaped in {page.name}")
    if not problems:
        return
    last = err_lines[-1][:300] if err_lines else ""
    record = {"family": family, **{k: str(v)[:300] for k, v in case.items()},
              "problems": problems, "rc": outcome.rc, "stderr_last": last}  # fmt: skip
    if REPORT:
        with open(REPORT, "a") as fh:
            fh.write(json.dumps(record) + "\n")
        return
    raise AssertionError(json.dumps(record, indent=1) + "\n" + outcome.err[-3000:])


def _reset(ws: dict[str, Any]) -> None:
    """Between cases: the inputs and ``--out`` as the fixture made them."""
    root: Path = ws["root"]
    for p in root.iterdir():
        if p.name not in ("in", "out", "cache"):
            shutil.rmtree(p, ignore_errors=True) if p.is_dir() else p.unlink()
    for p in (root / "out").iterdir():
        if p.name != "earlier":
            shutil.rmtree(p, ignore_errors=True) if p.is_dir() and not p.is_symlink() \
                else p.unlink()  # fmt: skip
    shutil.rmtree(root / "in", ignore_errors=True)
    (root / "in").mkdir()
    for name, text in ws["inputs"].items():
        (root / "in" / name).write_text(text)


# --- damage appliers -----------------------------------------------------------------------


def _damage_results(path: Path, target: str, value: Any) -> None:
    with np.load(path, allow_pickle=False) as data:
        arrays: dict[str, Any] = {k: data[k] for k in data.files}
    if target.startswith("meta:"):
        if target == "meta:merge":
            try:
                meta = json.loads(str(arrays["meta"])) | json.loads(value)
                value = json.dumps(meta)
            except (ValueError, TypeError):
                pass
        arrays["meta"] = np.array(value)
    elif value == "drop":
        arrays.pop(target, None)
    elif value == "nan":
        arrays[target] = np.full_like(arrays[target], np.nan, dtype=float)
    elif value == "empty":
        arrays[target] = np.zeros((0,))
    elif value == "shape":
        arrays[target] = np.zeros((3, 7, 2))
    elif value == "strings":
        arrays[target] = np.array(["a", "b"])
    else:  # a header that declares 100 G elements
        from fuzz_shapes import HUGE_HEADER

        arrays[target] = HUGE_HEADER
    path.write_bytes(npz_bytes(arrays))


def damage_folder(folder: Path, damages: list[tuple[str, str, Any]]) -> None:
    """Apply the damages of :func:`fuzz_shapes.run_folder_damage`."""
    for op, name, arg in damages:
        path = folder / name
        with contextlib.suppress(FileNotFoundError, IsADirectoryError, NotADirectoryError):
            if op == "delete":
                shutil.rmtree(path) if path.is_dir() else path.unlink()
            elif op == "truncate" and path.is_file():
                path.write_bytes(path.read_bytes()[:arg])
            elif op == "bytes":
                path.write_bytes(arg)
            elif op == "folder":
                if path.is_file():
                    path.unlink()
                path.mkdir(parents=True, exist_ok=True)
            elif op == "link":
                if path.is_file():
                    path.unlink()
                path.symlink_to("/etc/passwd")
            elif op == "deep_json":
                path.write_text("[" * 100_000 + "]" * 100_000)
            elif op == "yaml":
                path.write_text("a: &a [1,1,1,1,1,1,1,1]\nb: &b [" + ", ".join(["*a"] * 9)
                                + "]\nc: &c [" + ", ".join(["*b"] * 9) + "]\n")  # fmt: skip
            elif op == "results" and path.is_file():
                _damage_results(path, *arg)
            elif op == "hostile_meta" and (folder / "results.npz").is_file():
                _damage_results(folder / "results.npz", "meta:merge",
                                json.dumps({"experiment": PAYLOADS[0]}))  # fmt: skip
                cfg = folder / "config.yaml"
                if cfg.is_file():
                    cfg.write_text(cfg.read_text().replace("name: scara_sim1", "name: x"))


def make_partial(out: Path, template: Path, shape: dict[str, Any], tag: str) -> Path:
    """A partial folder of the given shape, as a killed run might leave (or worse)."""
    import subprocess

    from voltarm.sim.stream import SegmentStream

    path = out / f".run.{tag}.partial"
    path.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    owner = {"dead": f"{dead.pid} - {os.uname().nodename}\n", "garbage": "\x00\xff zz",
             "empty": "", "huge": f"{2**80} 1 h", "negative": "-5"}.get(shape["owner"])  # fmt: skip
    if owner is not None:
        (path / ".owner").write_text(owner)
    shutil.copy(template / "config.yaml", path / "config.yaml")
    if shape["arrays"] != "none" or shape["progress"] != "none":
        from voltarm.sim import SimResult

        result = SimResult.load(template / "results.npz")
        info = {
            "name": "run",
            "stamp": "20200101-000000",
            "summary": {"experiment": "run"},
            "products": ["figures"],
        }
        stream = SegmentStream(path, info, flush_every_s=0.0, max_cost_ratio=0.0)
        meta = {**result.meta, "ticks_planned": 10 * len(result)}
        stream(0, {k: v[:20] for k, v in result.signals.items()}, meta)
    root = path / "stream"
    edits = {
        ("progress", "rows_huge"): ("progress.json", '{"rows": 1e300, "signals": ["q"]}'),
        ("progress", "rows_negative"): ("progress.json", '{"rows": -3, "signals": ["q"]}'),
        ("progress", "rows_text"): ("progress.json", '{"rows": "many", "signals": "q"}'),
        ("progress", "deep"): ("progress.json", "[" * 100_000 + "]" * 100_000),
        ("progress", "bytes"): ("progress.json", "\x00\x01\x02"),
        ("progress", "no_signals"): ("progress.json", '{"rows": 20}'),
        ("info", "deep"): ("info.json", "{" * 50_000 + "}" * 50_000),
        ("info", "list"): ("info.json", "[1, 2]"),
        ("info", "hostile_name"): ("info.json", json.dumps({"name": PAYLOADS[0]})),
        ("meta", "garbage"): ("meta.json", "{{{"),
        ("meta", "no_period"): ("meta.json", '{"record_every": 1}'),
        ("arrays", "garbage_metadata"): ("q/zarr.json", "{nope"),
    }
    for (key, value), (name, text) in edits.items():
        if shape[key] == value and root.is_dir():
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            (root / name).write_text(text)
    if root.is_dir():
        for key, name in (("meta", "meta.json"), ("info", "info.json")):
            if shape[key] == "none":
                (root / name).unlink(missing_ok=True)
        if shape["arrays"] == "no_metadata":
            (root / "q" / "zarr.json").unlink(missing_ok=True)
        if shape["arrays"] == "truncated_chunk":
            for chunk in (root / "v").rglob("*"):
                if chunk.is_file() and chunk.name != "zarr.json":
                    chunk.write_bytes(chunk.read_bytes()[:10])
    if shape["record"] == "whole":
        shutil.copy(template / "results.npz", path / "results.npz")
        shutil.copy(template / "summary.json", path / "summary.json")
    elif shape["record"] == "garbage_summary":
        shutil.copy(template / "results.npz", path / "results.npz")
        (path / "summary.json").write_text('{"status": ')
    return path
