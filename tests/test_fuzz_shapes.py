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

import hashlib
import json
import os
import shutil
import sys
import time
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from conftest import CONFIGS, SCARA_MOTORS, SCARA_URDF
from fuzz_harness import (
    LIMIT_S,
    Outcome,
    _reset,
    _snapshot,
    check,
    damage_folder,
    make_partial,
    run_case,
)
from fuzz_shapes import (
    XSS,
    partial_folder,
    run_folder_damage,
    urdf_cache_entry,
    urdf_text,
    yaml_text,
)
from voltarm.cli import main

EXAMPLES = int(os.environ.get("VOLTARM_FUZZ_SHAPES", "5"))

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
