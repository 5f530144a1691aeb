"""A fuzzer of input *shapes* (issue 18, item 9): hostile YAML structure, URDF structure, damaged
run folders, orphan partial folders and planted cache entries, through every command.

For every case, as in ``tests/test_fuzz_inputs.py``: the exit status is 0, 2 or 3; stderr has at
most four lines and no traceback; nothing is written outside ``--out`` (the work folder holds
only the inputs, ``--out`` and the test's cache folder); a run folder written before stays
byte-identical; and no HTML page written holds the hostile markup unescaped. Each case runs in a
child forked from the test process (which has loaded and compiled everything once), so a case
gets a hard time limit (``VOLTARM_FUZZ_CASE_LIMIT`` seconds, default 20: a hang is a failure)
and a crash (a segfault) fails the case, not the test run.

``VOLTARM_FUZZ_SHAPES`` examples per family (default 5; Hypothesis' database is off, so each run
draws anew). ``VOLTARM_FUZZ_REPORT=FILE`` records every violation as a line of JSON in FILE and
lets the run go on, to list every distinct failure of a long run.

Families whose failures other branches of issue 18 fix are marked ``xfail`` (not strict) with
the owner named, for the lead to remove once they are merged:
``KNOWN_H1`` (HTML escaping, mesh paths, cache verification, nv = 0, library noise on stderr)
and ``KNOWN_H2`` (YAML alias, depth and duplicate-key limits, value bounds, ``results.npz``
validation, lazy grids, tune validation).
"""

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
import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from conftest import CONFIGS, SCARA_MOTORS, SCARA_URDF
from fuzz_shapes import (
    PAYLOADS,
    RAW_MARKUP,
    XSS,
    npz_bytes,
    partial_folder,
    run_folder_damage,
    urdf_cache_entry,
    urdf_text,
    yaml_text,
)
from voltarm.cli import main

EXAMPLES = int(os.environ.get("VOLTARM_FUZZ_SHAPES", "5"))
LIMIT_S = float(os.environ.get("VOLTARM_FUZZ_CASE_LIMIT", "20"))
REPORT = os.environ.get("VOLTARM_FUZZ_REPORT")

KNOWN_H1 = pytest.mark.xfail(
    reason="H1 (issue 18 items 1, 3, 4, 5, 10): HTML escaping, mesh paths, URDF-cache "
    "verification, nv = 0, C++ and library noise on stderr",
    strict=False,
)
KNOWN_H2 = pytest.mark.xfail(
    reason="H2 (issue 18 items 5, 6): YAML alias/depth/duplicate-key limits, value bounds, "
    "results.npz and run-folder validation, lazy grids, tune validation",
    strict=False,
)

FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    phases=[Phase.explicit, Phase.generate],  # no shrinking: a case is reported as drawn
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                           HealthCheck.data_too_large],
)  # fmt: skip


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


# --- the workspace ----------------------------------------------------------------------------


def _base_config(**outputs: Any) -> dict[str, Any]:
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


@pytest.fixture(scope="module")
def ws(tmp_path_factory: pytest.TempPathFactory) -> Any:
    from dask.distributed import LocalCluster

    base = tmp_path_factory.mktemp("shapes")
    root = base / "work"
    for sub in ("in", "out", "cache"):
        (root / sub).mkdir(parents=True)
    inputs = {"exp.yaml": yaml.safe_dump(_base_config()),
              "motors.yaml": SCARA_MOTORS.read_text(),
              "scenarios.yaml": yaml.safe_dump({"heavy": {"uncertainty.payload_mass": 1.0}}),
              **{f"{k}.yaml": yaml.safe_dump(v) for k, v in SPECS.items()}}  # fmt: skip
    for name, text in inputs.items():
        (root / "in" / name).write_text(text)
    (root / "in" / "play.yaml").write_text(yaml.safe_dump(_base_config(playback=True)))
    env = {"VOLTARM_URDF_CACHE": str(root / "cache")}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:  # the earlier run (with its playback page), in this process: everything loaded once
        assert main(["run", str(root / "in" / "play.yaml"), "--out", str(root / "out"),
                     "--quiet"]) == 0  # fmt: skip
        (made,) = (root / "out").iterdir()
        made.rename(root / "out" / "earlier")
        shutil.copytree(root / "out" / "earlier", base / "template")
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster:  # fmt: skip
            yield {"root": root, "inputs": inputs, "template": base / "template",
                   "earlier": _snapshot(root / "out" / "earlier"),
                   "scheduler": cluster.scheduler_address}  # fmt: skip
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


# --- YAML shapes ------------------------------------------------------------------------------

YAML_TARGETS = ["config", "config", "compare", "sweep", "motors", "scenarios", "set"]


@KNOWN_H2
@FUZZ
@given(data=st.data())
def test_yaml_shapes_keep_the_contract(data: st.DataObject, ws: dict[str, Any]) -> None:
    _reset(ws)
    root = ws["root"]
    target = data.draw(st.sampled_from(YAML_TARGETS), label="target")
    inp, out = root / "in", str(root / "out")
    base: Any = {"config": _base_config(), "compare": SPECS["compare"], "sweep": SPECS["sweep"],
                 "motors": yaml.safe_load(SCARA_MOTORS.read_text()),
                 "scenarios": {"heavy": {"uncertainty.payload_mass": 1.0}},
                 "set": {"kp": [1.0, 2.0]}}[target]  # fmt: skip
    text = data.draw(yaml_text(base), label="yaml")
    if target in ("config", "motors"):
        if target == "config":
            (inp / "exp.yaml").write_text(text)
        else:
            (inp / "motors.yaml").write_text(text)
            config = _base_config()
            config["motors"] = "motors.yaml"
            (inp / "exp.yaml").write_text(yaml.safe_dump(config))
        command = data.draw(st.sampled_from(["run", "check", "tune", "info"]), label="command")
        args = {
            "run": ["run", "in/exp.yaml", "--out", out, "--quiet"],
            "check": ["check", "in/exp.yaml"],
            "tune": [
                "tune",
                "in/exp.yaml",
                "--trials",
                "1",
                "--out",
                out,
                "--quiet",
                "--scheduler",
                ws["scheduler"],
            ],
            "info": ["info", str(SCARA_URDF), "--motors", "in/motors.yaml"],
        }[command]
    elif target in ("compare", "sweep"):
        (inp / f"{target}.yaml").write_text(text)
        args = [target, f"in/{target}.yaml", "--out", out]
        args += ["--quiet", "--limit", "0"] if target == "sweep" else []  # fmt: skip
    elif target == "scenarios":
        (inp / "scenarios.yaml").write_text(text)
        args = ["tune", "in/exp.yaml", "--trials", "1", "--out", out, "--quiet", "--scheduler",
                ws["scheduler"], "--scenario", "in/scenarios.yaml"]  # fmt: skip
    else:
        args = ["check", "in/exp.yaml", "--set", f"controller.kp={text}"]
    check(ws, "yaml", {"target": target, "args": args[0], "yaml": text[:300]},
          run_case(args, root))  # fmt: skip


# --- URDF shapes ------------------------------------------------------------------------------


@KNOWN_H1
@FUZZ
@given(data=st.data())
def test_urdf_shapes_keep_the_contract(data: st.DataObject, ws: dict[str, Any]) -> None:
    _reset(ws)
    root, inp = ws["root"], ws["root"] / "in"
    urdf, links = data.draw(urdf_text(), label="urdf")
    (inp / "arm.urdf").write_text(urdf)
    (inp / "part.stl").write_text("solid p\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"
                                  "vertex 0.01 0 0\nvertex 0 0.01 0\nendloop\nendfacet\n"
                                  "endsolid p\n")  # fmt: skip
    config = _base_config(playback=data.draw(st.booleans(), label="playback"))
    config["robot"] = {"urdf": "arm.urdf", "end_effector": data.draw(st.sampled_from(links))}
    config["motors"] = None
    config["controller"] = {"type": "fuzzy_task_space", "gains": "auto"}
    config["trajectory"] = {"type": "circle", "relative": True, "center": [0, 0, 0],
                            "radius": 0.01, "period": 2.0}  # fmt: skip
    (inp / "exp.yaml").write_text(yaml.safe_dump(config))
    command = data.draw(st.sampled_from(["run", "run", "check", "info"]), label="command")
    args = {
        "run": ["run", "in/exp.yaml", "--out", str(root / "out"), "--quiet"],
        "check": ["check", "in/exp.yaml"],
        "info": ["info", "in/arm.urdf"],
    }[command]
    check(ws, "urdf", {"command": command, "urdf": urdf}, run_case(args, root))


# --- damaged run folders ----------------------------------------------------------------------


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


@KNOWN_H2
@KNOWN_H1
@FUZZ
@given(damages=run_folder_damage(), command=st.sampled_from(["export", "export", "play",
                                                             "figures"]))  # fmt: skip
def test_damaged_run_folders_keep_the_contract(
    damages: list[tuple[str, str, Any]], command: str, ws: dict[str, Any]
) -> None:
    _reset(ws)
    root = ws["root"]
    folder = root / "out" / "damaged"
    shutil.copytree(ws["template"], folder, symlinks=True)
    damage_folder(folder, damages)
    args = {"export": ["export", str(folder), "--html", str(root / "out" / "p.html")],
            "play": ["play", str(folder), "--loops", "1", "--speed", "50", "--fps", "2"],
            "figures": ["figures", str(folder)]}[command]  # fmt: skip
    check(ws, "run_folder", {"command": command, "damages": damages}, run_case(args, root))


# --- orphan partial folders (issue 18 item 7: this branch's own) ------------------------------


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


@FUZZ
@given(shapes=st.lists(partial_folder(), min_size=1, max_size=3),
       command=st.sampled_from(["recover", "run", "figures"]))  # fmt: skip
def test_orphan_partial_folders_keep_the_contract(
    shapes: list[dict[str, Any]], command: str, ws: dict[str, Any]
) -> None:
    _reset(ws)
    root, out = ws["root"], ws["root"] / "out"
    for i, shape in enumerate(shapes):
        make_partial(out, ws["template"], shape, f"orphan{i}")
    args = {"recover": ["recover", str(out)],
            "run": ["run", "in/exp.yaml", "--out", str(out), "--quiet"],
            "figures": ["recover", str(out)]}[command]  # fmt: skip
    outcome = run_case(args, root)
    check(ws, "partial", {"command": command, "shapes": shapes}, outcome)
    # what was kept is a run folder that loads, and the products it lists can be written
    for folder in out.iterdir():
        if folder.name.startswith(".") or folder.name == "earlier" or not folder.is_dir():
            continue
        if command == "figures":
            check(ws, "partial", {"command": "figures", "shapes": shapes},
                  run_case(["figures", str(folder)], root))  # fmt: skip
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["status"] in ("completed", "failed", "diverged", "incomplete"), summary
        assert XSS not in folder.name


# --- planted URDF-cache entries ---------------------------------------------------------------


@KNOWN_H1
@FUZZ
@given(entry=urdf_cache_entry(), command=st.sampled_from(["run", "check", "info"]),
       negative_mass=st.booleans())  # fmt: skip
def test_planted_urdf_cache_entries_keep_the_contract(
    entry: bytes, command: str, negative_mass: bool, ws: dict[str, Any]
) -> None:
    _reset(ws)
    root, inp = ws["root"], ws["root"] / "in"
    text = SCARA_URDF.read_text()
    if negative_mass:  # the cache must not let an invalid URDF through
        text = text.replace('<mass value="', '<mass value="-', 1)
    (inp / "arm.urdf").write_text(text)
    cache = root / "cache"
    shutil.rmtree(cache, ignore_errors=True)
    cache.mkdir()
    (cache / (hashlib.sha256(text.encode()).hexdigest()[:32] + ".json")).write_bytes(entry)
    config = _base_config()
    config["robot"]["urdf"] = "arm.urdf"
    (inp / "exp.yaml").write_text(yaml.safe_dump(config))
    args = {
        "run": ["run", "in/exp.yaml", "--out", str(root / "out"), "--quiet"],
        "check": ["check", "in/exp.yaml"],
        "info": ["info", "in/arm.urdf"],
    }[command]
    outcome = run_case(args, root)
    check(ws, "urdf_cache", {"command": command, "negative_mass": negative_mass,
                             "entry": entry[:80]}, outcome)  # fmt: skip
    if negative_mass and outcome.rc == 0 and command != "info":
        raise AssertionError(f"a planted cache entry let a negative mass through ({command})")


# --- a damaged numba cache (opt-in: a damaged entry costs its kernel's compilation) -----------

NUMBA_EXAMPLES = int(os.environ.get("VOLTARM_FUZZ_NUMBA", "0"))
NUMBA_DAMAGE = ["truncate_index", "garbage_index", "garbage_data", "junk_files", "delete_data",
                "read_only"]  # fmt: skip


@KNOWN_H1
@pytest.mark.skipif(NUMBA_EXAMPLES == 0, reason="VOLTARM_FUZZ_NUMBA=N runs N cases (each may "
                    "compile a kernel anew: 10 to 30 s)")  # fmt: skip
@settings(FUZZ, max_examples=max(1, NUMBA_EXAMPLES))
@given(damage=st.sampled_from(NUMBA_DAMAGE), seed=st.integers(0, 10**6))
def test_damaged_numba_cache_keeps_the_contract(damage: str, seed: int, ws: dict[str, Any]) -> None:
    import subprocess

    from conftest import ROOT
    from voltarm.kernels import cache_dir

    _reset(ws)
    root = ws["root"]
    cache = root / "cache" / "numba"
    shutil.rmtree(cache, ignore_errors=True)
    shutil.copytree(cache_dir(), cache)
    suffix = ".nbi" if damage.endswith("index") else ".nbc"
    files = sorted(p for p in cache.rglob(f"*{suffix}") if p.is_file())
    rng = np.random.default_rng(seed)
    picked = [files[i] for i in rng.choice(len(files), size=min(3, len(files)), replace=False)]
    for path in picked:
        if damage == "truncate_index" and path.suffix == ".nbi":
            path.write_bytes(path.read_bytes()[:7])
        elif damage == "garbage_index" and path.suffix == ".nbi":
            path.write_bytes(rng.bytes(64))
        elif damage == "garbage_data" and path.suffix == ".nbc":
            path.write_bytes(rng.bytes(256))
        elif damage == "delete_data" and path.suffix == ".nbc":
            path.unlink()
    if damage == "junk_files":
        for i in range(5):
            (cache / f"junk{i}.nbi").write_bytes(rng.bytes(32))
    if damage == "read_only":
        for p in [cache, *cache.rglob("*")]:
            p.chmod(0o555 if p.is_dir() else 0o444)
    pycache = ROOT / "src" / "voltarm" / "kernels" / "__pycache__"
    before = sorted(p.name for p in pycache.iterdir()) if pycache.is_dir() else []
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT / "src"),
           "VOLTARM_URDF_CACHE": str(root / "cache")}  # fmt: skip
    start = time.monotonic()
    try:
        done = subprocess.run([sys.executable, "-m", "voltarm.cli", "run", "in/exp.yaml", "--out",
                               str(root / "out"), "--quiet"], cwd=root, env=env,
                              capture_output=True, text=True, timeout=LIMIT_S * 6)  # fmt: skip
        outcome = Outcome(done.returncode, done.stdout, done.stderr, time.monotonic() - start)
    except subprocess.TimeoutExpired:
        outcome = Outcome(None, "", "", time.monotonic() - start)
    finally:
        for p in [cache, *cache.rglob("*")]:
            p.chmod(0o755 if p.is_dir() else 0o644)
    check(ws, "numba_cache", {"damage": damage, "files": [p.name for p in picked]}, outcome)
    after = sorted(p.name for p in pycache.iterdir()) if pycache.is_dir() else []
    assert after == before, "numba wrote into the package's source tree"
