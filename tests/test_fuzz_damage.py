"""A fuzzer of input *shapes* (issue 18, item 9), part 2: damaged run folders, orphan partial
folders and damaged caches, through every command that reads them (``export``, ``play --loops
1``, ``figures``, ``recover``, ``info``, and ``run``, ``check``, ``compare``, ``sweep`` and
``tune`` into a folder that holds them or with the cache damaged). The contract, the harness and
the environment variables are those of ``tests/test_fuzz_shapes.py`` (part 1); in addition, a
command that only reads a damaged run folder or another process's partial folder (``recover``,
``run`` into the same ``--out``, ``info``) leaves it byte-identical.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ROOT, SCARA_URDF
from fuzz_apply import damage_folder, make_partial, plant_cache
from fuzz_damage import (
    damage_labels,
    partial_folder,
    partial_labels,
    run_folder_damage,
    urdf_cache_entry,
    urdf_cache_shape,
)
from fuzz_harness import (
    FUZZ,
    LIMIT_S,
    Outcome,
    base_config,
    check,
    reset,
    run_case,
    snapshot,
)
from fuzz_shapes import XSS


def _study(ws: dict[str, Any], command: str) -> list[str]:
    out = str(ws["root"] / "out")
    return {"compare": ["compare", "in/compare.yaml", "--out", out],
            "sweep": ["sweep", "in/sweep.yaml", "--out", out, "--quiet", "--limit", "0"],
            "tune": ["tune", "in/exp.yaml", "--trials", "1", "--out", out, "--quiet",
                     "--scheduler", ws["scheduler"]],
            "run": ["run", "in/exp.yaml", "--out", out, "--quiet"],
            "check": ["check", "in/exp.yaml"]}[command]  # fmt: skip


# --- damaged run folders ----------------------------------------------------------------------

FOLDER_COMMANDS = ["export", "export", "play", "figures", "recover", "run", "info"]
READ_ONLY = ("recover", "run", "info")  # they leave the damaged folder as it is


@pytest.mark.slow
@FUZZ
@given(damages=run_folder_damage(), command=st.sampled_from(FOLDER_COMMANDS),
       target=st.sampled_from(["new", "new", "new", "loop", "decoy", "dangling"]))  # fmt: skip
def test_damaged_run_folders_keep_the_contract(
    damages: list[tuple[str, str, Any]], command: str, target: str, fuzz_ws: dict[str, Any]
) -> None:
    ws = fuzz_ws
    reset(ws)
    root = ws["root"]
    folder = root / "out" / "damaged"
    shutil.copytree(ws["template"], folder, symlinks=True)
    damage_folder(folder, damages)
    html = root / "out" / "p.html"
    if command == "export" and target != "new":  # the page's name already taken
        links = {"loop": html, "decoy": ws["base"] / "decoy" / "decoy.txt",
                 "dangling": root / "out" / "gone" / "p.html"}  # fmt: skip
        html.symlink_to(links[target])
    args = {"export": ["export", str(folder), "--html", str(html)],
            "play": ["play", str(folder), "--loops", "1", "--speed", "50", "--fps", "2"],
            "figures": ["figures", str(folder)], "recover": ["recover", str(root / "out")],
            "info": ["info", str(folder / "robot" / "robot.urdf")],
            "run": _study(ws, "run")}[command]  # fmt: skip
    unchanged = {folder: snapshot(folder)} if command in READ_ONLY else {}
    labels = damage_labels(damages) + [f"html:{target}"] * (command == "export")
    check(ws, "run_folder", command, labels, {"damages": damages},
          run_case(args, root), unchanged)  # fmt: skip


# --- orphan partial folders -------------------------------------------------------------------

PARTIAL_COMMANDS = ["recover", "recover", "run", "figures", "compare", "sweep", "tune"]


@pytest.mark.slow
@FUZZ
@given(shapes=st.lists(partial_folder(), min_size=1, max_size=6),
       command=st.sampled_from(PARTIAL_COMMANDS))  # fmt: skip
def test_orphan_partial_folders_keep_the_contract(
    shapes: list[dict[str, Any]], command: str, fuzz_ws: dict[str, Any]
) -> None:
    ws = fuzz_ws
    reset(ws)
    root, out = ws["root"], ws["root"] / "out"
    made = [make_partial(out, ws["template"], shape, f"orphan{i}")
            for i, shape in enumerate(shapes)]  # fmt: skip
    live = {p: snapshot(p) for p, s in zip(made, shapes, strict=True)
            if s["kind"] == "folder" and s["owner"] in ("live", "other_host")}  # fmt: skip
    args = ["recover", str(out)] if command in ("recover", "figures") else _study(ws, command)
    labels = sorted({label for shape in shapes for label in partial_labels(shape)})
    labels.append(f"partial:count:{len(shapes)}")
    check(ws, "partial", command, labels, {"shapes": shapes}, run_case(args, root), live)
    for p in live:  # another process's folder is never taken
        assert p.is_dir(), f"{p.name} of a live owner was taken"
    for folder in out.iterdir():  # what was kept is a run folder that loads
        if folder.name.startswith(".") or folder.name == "earlier" or not folder.is_dir():
            continue
        if (folder / "summary.json").is_file() and "-incomplete" in folder.name:
            summary = json.loads((folder / "summary.json").read_text())
            assert summary["status"] == "incomplete", summary
        assert XSS not in folder.name and ".." not in folder.name
        if command == "figures":
            check(ws, "partial", "figures", labels, {"shapes": shapes},
                  run_case(["figures", str(folder)], root))  # fmt: skip


# --- damaged URDF caches ----------------------------------------------------------------------

CACHE_COMMANDS = ["run", "run", "check", "info", "compare", "sweep", "tune", "export", "play",
                  "figures"]  # fmt: skip


@pytest.mark.slow
@FUZZ
@given(entry=urdf_cache_entry(), shape=urdf_cache_shape(),
       command=st.sampled_from(CACHE_COMMANDS), negative_mass=st.booleans())  # fmt: skip
def test_damaged_urdf_caches_keep_the_contract(
    entry: tuple[str, bytes], shape: str, command: str, negative_mass: bool,
    fuzz_ws: dict[str, Any],
) -> None:  # fmt: skip
    ws = fuzz_ws
    reset(ws)
    root, inp = ws["root"], ws["root"] / "in"
    text = SCARA_URDF.read_text()
    if negative_mass and command not in ("export", "play", "figures"):
        text = text.replace('<mass value="', '<mass value="-', 1)  # the cache must not pass it
    (inp / "arm.urdf").write_text(text)
    config = base_config()
    config["robot"]["urdf"] = "arm.urdf"
    (inp / "exp.yaml").write_text(yaml.safe_dump(config))
    earlier = root / "out" / "earlier"
    robot_text = (earlier / "robot" / "robot.urdf").read_text()
    plant_cache(root / "cache", shape, entry[0], entry[1],
                robot_text if command in ("export", "play") else text, ws["entry"])  # fmt: skip
    args = {"info": ["info", "in/arm.urdf"],
            "export": ["export", str(earlier), "--html", str(root / "out" / "p.html")],
            "play": ["play", str(earlier), "--loops", "1", "--speed", "50", "--fps", "2"],
            "figures": ["figures", str(earlier)]}.get(command) or _study(ws, command)  # fmt: skip
    if command == "figures":  # the earlier run must stay as it is: its copy instead
        shutil.copytree(earlier, root / "out" / "copy")
        args = ["figures", str(root / "out" / "copy")]
    outcome = run_case(args, root)
    labels = [f"cache:{shape}", f"cache_entry:{entry[0]}"] + ["urdf:negative_mass"] * (
        text != SCARA_URDF.read_text()
    )
    check(ws, "urdf_cache", command, labels, {"entry": entry[1][:80]}, outcome)
    if text != SCARA_URDF.read_text() and outcome.rc == 0 and command in ("run", "check"):
        raise AssertionError(f"a planted cache entry let a negative mass through ({command})")
    if not (root / "cache").is_symlink() and (root / "cache").is_dir():
        for p in (root / "cache").iterdir():  # what voltarm wrote there is an entry it trusts
            assert p.is_symlink() or p.suffix in (".json", ".tmp") or not p.is_file(), p


# --- a damaged numba cache (opt-in: a damaged entry costs its kernel's compilation) -----------

NUMBA_EXAMPLES = int(os.environ.get("VOLTARM_FUZZ_NUMBA", "0"))
NUMBA_DAMAGE = ["truncate_index", "garbage_index", "garbage_data", "junk_files", "delete_data",
                "read_only", "index_is_folder", "link_to_decoy"]  # fmt: skip


def _damage_numba(cache: Path, damage: str, seed: int, decoy: Path) -> list[str]:
    suffix = ".nbi" if damage.endswith("index") or damage == "index_is_folder" else ".nbc"
    files = sorted(p for p in cache.rglob(f"*{suffix}") if p.is_file())
    rng = np.random.default_rng(seed)
    picked = [files[i] for i in rng.choice(len(files), size=min(3, len(files)), replace=False)]
    for path in picked:
        if damage == "truncate_index":
            path.write_bytes(path.read_bytes()[:7])
        elif damage == "garbage_index":
            path.write_bytes(rng.bytes(64))
        elif damage == "garbage_data":
            path.write_bytes(rng.bytes(256))
        elif damage == "delete_data":
            path.unlink()
        elif damage == "index_is_folder":
            path.unlink()
            path.mkdir()
        elif damage == "link_to_decoy":
            path.unlink()
            path.symlink_to(decoy)
    if damage == "junk_files":
        for i in range(5):
            (cache / f"junk{i}.nbi").write_bytes(rng.bytes(32))
    if damage == "read_only":
        for p in [cache, *cache.rglob("*")]:
            p.chmod(0o555 if p.is_dir() else 0o444)
    return [p.name for p in picked]


@pytest.mark.skipif(NUMBA_EXAMPLES == 0, reason="VOLTARM_FUZZ_NUMBA=N runs N cases (each may "
                    "compile a kernel anew: 10 to 30 s)")  # fmt: skip
@settings(FUZZ, max_examples=max(1, NUMBA_EXAMPLES))
@given(damage=st.sampled_from(NUMBA_DAMAGE), seed=st.integers(0, 10**6),
       command=st.sampled_from(["run", "run", "check"]))  # fmt: skip
def test_damaged_numba_cache_keeps_the_contract(
    damage: str, seed: int, command: str, fuzz_ws: dict[str, Any]
) -> None:
    from voltarm.kernels import cache_dir

    ws = fuzz_ws
    reset(ws)
    root = ws["root"]
    cache = root / "cache" / "numba"
    shutil.rmtree(cache, ignore_errors=True)
    shutil.copytree(cache_dir(), cache)
    picked = _damage_numba(cache, damage, seed, ws["base"] / "decoy" / "decoy.txt")
    pycache = ROOT / "src" / "voltarm" / "kernels" / "__pycache__"
    before = sorted(p.name for p in pycache.iterdir()) if pycache.is_dir() else []
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT / "src"),
           "VOLTARM_URDF_CACHE": str(root / "cache")}  # fmt: skip
    start = time.monotonic()
    try:  # a fresh process: the kernels are loaded from the damaged cache, not this one's
        done = subprocess.run([sys.executable, "-m", "voltarm.cli", *_study(ws, command)],
                              cwd=root, env=env, capture_output=True, text=True,
                              timeout=LIMIT_S * 6)  # fmt: skip
        outcome = Outcome(done.returncode, done.stdout, done.stderr, time.monotonic() - start)
    except subprocess.TimeoutExpired:
        outcome = Outcome(None, "", "", time.monotonic() - start)
    finally:
        for p in [cache, *cache.rglob("*")]:
            if not p.is_symlink():
                p.chmod(0o755 if p.is_dir() else 0o644)
    check(ws, "numba_cache", command, [f"numba:{damage}"], {"files": picked}, outcome)
    after = sorted(p.name for p in pycache.iterdir()) if pycache.is_dir() else []
    assert after == before, "numba wrote into the package's source tree"
