"""A fuzzer of input *shapes* (issue 18, item 9), part 1: hostile YAML structure and hostile URDF
structure, through every command that reads them (``run``, ``check``, ``compare``, ``sweep``,
``tune``, ``info``, and ``export``, ``play --loops 1`` and ``figures`` of what a hostile run
wrote). Part 2, damaged run folders, partial folders and caches, is
``tests/test_fuzz_damage.py``; the strategies are in ``tests/fuzz_shapes.py`` and
``tests/fuzz_damage.py``, the harness in ``tests/fuzz_harness.py``.

For every case, as in ``tests/test_fuzz_inputs.py``: the exit status is 0, 2 or 3; stderr has at
most four lines and no traceback; nothing is written outside ``--out`` (the work folder holds
only the inputs, ``--out`` and the cache, and the decoys the links point to are untouched); a
run folder written before stays byte-identical; no HTML page written holds the hostile markup
unescaped, and a page holding a payload runs no script of it in Chromium. Each case runs in a
child forked from the test process (which has loaded and compiled everything once), so a case
gets a hard time limit (a hang is a failure) and a crash fails the case, not the test run.

``VOLTARM_FUZZ_SHAPES`` examples per family (default 4; Hypothesis' database is off, so each run
draws anew); ``VOLTARM_FUZZ_REPORT=FILE`` records every case (``bench/fuzz_report.py FILE``
summarises them) and lets a run go on past a violation.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from hypothesis import given
from hypothesis import strategies as st

from conftest import SCARA_MOTORS, SCARA_URDF
from fuzz_harness import FUZZ, SPECS, base_config, check, reset, run_case
from fuzz_shapes import urdf_text, yaml_text

STL = ("solid p\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.01 0 0\n"
       "vertex 0 0.01 0\nendloop\nendfacet\nendsolid p\n")  # fmt: skip


def _study(ws: dict[str, Any], command: str, out: str, points: bool) -> list[str]:
    """The arguments of a study command on the work folder's inputs (``points``: run one)."""
    if command == "compare":
        return ["compare", "in/compare.yaml", "--out", out]
    if command == "sweep":
        limit = ["--limit", "1", "--scheduler", ws["scheduler"]] if points else ["--limit", "0"]
        return ["sweep", "in/sweep.yaml", "--out", out, "--quiet", *limit]
    return ["tune", "in/exp.yaml", "--trials", "1", "--out", out, "--quiet", "--scheduler",
            ws["scheduler"]]  # fmt: skip


def _experiment_args(ws: dict[str, Any], command: str, points: bool) -> list[str]:
    out = str(ws["root"] / "out")
    if command == "run":
        return ["run", "in/exp.yaml", "--out", out, "--quiet"]
    if command == "check":
        return ["check", "in/exp.yaml"]
    if command == "info":
        return ["info", str(SCARA_URDF), "--motors", "in/motors.yaml"]
    return _study(ws, command, out, points)


# --- YAML shapes ------------------------------------------------------------------------------

YAML_TARGETS = {  # what the hostile text is, and the commands that read it
    "config": ["run", "check", "tune", "compare", "sweep"],
    "motors": ["run", "check", "tune", "info"],
    "compare": ["compare"], "sweep": ["sweep"], "scenarios": ["tune"], "set": ["check", "run"],
}  # fmt: skip
SET_KEYS = ["controller.kp", "trajectory", "disturbance", "robot.locked_joints", "motors",
            "uncertainty", "robot.urdf", "outputs.dir", "name", "robot"]  # fmt: skip


@FUZZ
@given(data=st.data())
def test_yaml_shapes_keep_the_contract(data: st.DataObject, fuzz_ws: dict[str, Any]) -> None:
    ws = fuzz_ws
    reset(ws)
    root = ws["root"]
    inp = root / "in"
    target = data.draw(st.sampled_from(sorted(YAML_TARGETS)), label="target")
    command = data.draw(st.sampled_from(YAML_TARGETS[target]), label="command")
    base: Any = {"config": base_config(), "compare": SPECS["compare"], "sweep": SPECS["sweep"],
                 "motors": yaml.safe_load(SCARA_MOTORS.read_text()),
                 "scenarios": {"heavy": {"uncertainty.payload_mass": 1.0}},
                 "set": {"kp": [1.0, 2.0]}}[target]  # fmt: skip
    text, labels = data.draw(yaml_text(base), label="yaml")
    points = data.draw(st.booleans(), label="points")
    args = _experiment_args(ws, command, points)
    if target == "config":
        (inp / "exp.yaml").write_text(text)
    elif target == "motors":
        (inp / "motors.yaml").write_text(text)
        config = base_config()
        config["motors"] = "motors.yaml"
        (inp / "exp.yaml").write_text(yaml.safe_dump(config))
    elif target in ("compare", "sweep"):
        (inp / f"{target}.yaml").write_text(text)
    elif target == "scenarios":
        (inp / "scenarios.yaml").write_text(text)
        args += ["--scenario", "in/scenarios.yaml"]
    else:
        key = data.draw(st.sampled_from(SET_KEYS), label="key")
        args += ["--set", f"{key}={text}"]
    check(ws, "yaml", command, [f"target:{target}", *labels], {"args": args, "yaml": text},
          run_case(args, root))  # fmt: skip


# --- URDF shapes ------------------------------------------------------------------------------

URDF_COMMANDS = ["run", "run", "run", "check", "info", "compare", "sweep", "tune"]
FOLLOW_UPS = ["export", "play", "figures"]


#: How the config names the URDF and the motors: the file, or a link to it, a link that loops,
#: a dangling link, a folder.
PATHS = ["file"] * 9 + ["link", "loop", "dangling", "folder"]


def _path(inp: Path, name: str, kind: str, target: str) -> str:
    """A name for ``target`` (in ``inp``) of the given kind, made on disk."""
    if kind == "file":
        return target
    path = inp / name
    if kind == "folder":
        path.mkdir()
    else:
        path.symlink_to({"link": inp / target, "loop": path, "dangling": inp / "gone"}[kind])
    return name


def _write_arm(ws: dict[str, Any], urdf: str) -> None:
    inp = ws["root"] / "in"
    (inp / "arm").mkdir()
    (inp / "arm" / "arm.urdf").write_text(urdf.replace("@IN@", str(inp)))
    for stl in (inp / "arm" / "part.stl", inp / "part.stl"):
        stl.write_text(STL)
    (inp / "arm" / "link.stl").symlink_to(ws["base"] / "decoy" / "decoy.txt")
    (inp / "arm" / "loop.stl").symlink_to(inp / "arm" / "loop.stl")


def _follow_up(ws: dict[str, Any], command: str, labels: list[str], case: dict[str, Any]
               ) -> None:  # fmt: skip
    """``export``, ``play`` or ``figures`` of the run folder a hostile run wrote."""
    root = ws["root"]
    folders = [p for p in (root / "out").iterdir()
               if p.is_dir() and not p.name.startswith(".") and p.name != "earlier"]  # fmt: skip
    if not folders:
        return
    folder = str(folders[0])
    args = {"export": ["export", folder, "--html", str(root / "out" / "shared.html")],
            "play": ["play", folder, "--loops", "1", "--speed", "50", "--fps", "2"],
            "figures": ["figures", folder]}[command]  # fmt: skip
    check(ws, "urdf", command, labels, case, run_case(args, root))


@FUZZ
@given(data=st.data())
def test_urdf_shapes_keep_the_contract(data: st.DataObject, fuzz_ws: dict[str, Any]) -> None:
    ws = fuzz_ws
    reset(ws)
    root = ws["root"]
    urdf, links, labels = data.draw(urdf_text(), label="urdf")
    _write_arm(ws, urdf)
    config = base_config(playback=data.draw(st.booleans(), label="playback"))
    inp = root / "in"
    kinds = [data.draw(st.sampled_from(PATHS), label=f"{what} path") for what in ("urdf", "motors")]
    labels += [f"path:urdf:{kinds[0]}", f"path:motors:{kinds[1]}"]
    frame = data.draw(st.sampled_from(["tool0"] * 4 + links), label="end_effector")
    config["robot"] = {"urdf": _path(inp, "arm.link", kinds[0], "arm/arm.urdf"),
                       "end_effector": frame}  # fmt: skip
    config["motors"] = None if kinds[1] == "file" else _path(inp, "m.link", kinds[1], "motors.yaml")
    config["controller"] = {"type": "fuzzy_task_space", "gains": "auto"}
    config["trajectory"] = {"type": "circle", "relative": True, "center": [0, 0, 0],
                            "radius": 0.01, "period": 2.0}  # fmt: skip
    (root / "in" / "exp.yaml").write_text(yaml.safe_dump(config))
    command = data.draw(st.sampled_from(URDF_COMMANDS), label="command")
    if command == "info":
        args = ["info", "in/arm/arm.urdf"]
    else:
        args = _experiment_args(ws, command, points=True)
    case = {"urdf": urdf}
    check(ws, "urdf", command, labels, case, run_case(args, root))
    if command == "run":
        _follow_up(ws, data.draw(st.sampled_from(FOLLOW_UPS), label="follow_up"), labels, case)


def test_the_harness_sees_a_violation(fuzz_ws: dict[str, Any]) -> None:
    """The contract can fail: a traceback, an unknown exit status, too many lines, a write
    outside ``--out`` and one through a link are each seen (the fuzzer is not vacuous)."""
    from fuzz_harness import Outcome, problems

    ws = fuzz_ws
    reset(ws)
    assert problems(ws, Outcome(0, "", "", 0), {}) == []
    err = "Traceback (most recent call last):\n" + "x\n" * 5
    assert problems(ws, Outcome(1, "", err, 0), {}) == ["exit status 1", "traceback",
                                                         "6 lines on stderr"]  # fmt: skip
    (ws["root"] / "stray").write_text("x")
    decoy = ws["base"] / "decoy" / "decoy.txt"
    kept = decoy.read_text()
    decoy.write_text("written through a link")
    try:
        assert problems(ws, Outcome(None, "", "", 0), {})[1:] == [
            "wrote outside --out: ['stray']",
            "wrote through a link, outside the work folder",
        ]
    finally:
        decoy.write_text(kept)
        reset(ws)
