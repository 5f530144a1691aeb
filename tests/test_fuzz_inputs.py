"""A property-based test of the command line's contract (issue 13): valid experiments and study
specs mutated at random (types, NaN and infinities, signs, huge and tiny values, missing and
unknown keys, random bytes) never give a traceback.

For every example: the exit status is 0, 2 or 3; stderr has at most a few lines and no
traceback; nothing is written outside ``--out`` (the work folder holds only the inputs and
``--out``); and a run folder written before the test stays byte-identical.

The commands run in-process (``voltarm.cli.main``) with short runs; the tick and step limits
are lowered for the test, so that a mutated duration or sampling period is refused quickly
rather than run for minutes. ``EXAMPLES`` examples per run (Hypothesis' database is off, so
each run draws anew from its seed).
"""

from __future__ import annotations

import copy
import hashlib
import math
import os
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import CONFIGS, SCARA_MOTORS, SCARA_URDF
from voltarm.cli import main

EXAMPLES = int(os.environ.get("VOLTARM_FUZZ_EXAMPLES", "100"))


def _base_config() -> dict[str, Any]:
    raw = yaml.safe_load((CONFIGS / "scara_sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(SCARA_URDF)
    raw["motors"] = str(SCARA_MOTORS)
    raw["duration"] = 0.05
    raw["monitor"] = {"path_samples": 20}
    raw["outputs"] = {"figures": False, "playback": False}
    return raw


def _base_compare() -> dict[str, Any]:
    return {
        "name": "cmp",
        "scenarios": {"s": {"config": "exp.yaml", "set": {"duration": 0.02}}},
        "common": {"monitor.path_samples": 10},
        "variants": {"paper": {}, "pd": {"controller": {"type": "task_pd"}}},
    }


def _base_sweep() -> dict[str, Any]:
    return {
        "name": "sw",
        "config": "exp.yaml",
        "common": {"duration": 0.02},
        "grid": {"controller.alpha": [0.0, 0.1], "controller.kd": [100.0]},
    }


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            out.extend(_paths(value, (*prefix, key)))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            out.extend(_paths(value, (*prefix, i)))
    return out


SPECIAL = [0, -1, 1, -0.0, 1e-320, 1e-9, 1e9, 1e300, -1e300, math.nan, math.inf, -math.inf, True,
           False, None, "", "..", "/tmp/x", "../../y", 2**64, -(2**63)]  # fmt: skip

values = st.recursive(
    st.one_of(
        st.sampled_from(SPECIAL),
        st.integers(-(10**12), 10**12),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=8),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)


@st.composite
def mutated(draw: st.DrawFn, base: dict[str, Any]) -> dict[str, Any] | bytes:
    """``base`` with one to three random changes, or random bytes."""
    if draw(st.integers(0, 19)) == 0:
        return draw(st.binary(min_size=0, max_size=200))
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        *parents, last = path
        node: Any = doc
        for p in parents:
            node = node[p]
        op = draw(st.sampled_from(["set", "set", "set", "scale", "delete", "unknown"]))
        if op == "delete" and isinstance(node, dict):
            del node[last]
        elif op == "unknown" and isinstance(node, dict):
            node[draw(st.text(min_size=1, max_size=6))] = draw(values)
        elif op == "scale" and isinstance(node[last], int | float):
            node[last] = node[last] * draw(st.sampled_from([-1, 0, 1e-12, 1e12, math.inf]))
        else:
            node[last] = draw(values)
    return doc


def _write(path: Path, doc: dict[str, Any] | bytes) -> None:
    if isinstance(doc, bytes):
        path.write_bytes(doc)
    else:
        path.write_text(yaml.safe_dump(doc, allow_unicode=True))


def _snapshot(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("fuzz")
    out = root / "out"
    earlier = out / "earlier"
    inputs = root / "in"
    inputs.mkdir()
    _write(inputs / "exp.yaml", _base_config())
    assert main(["run", str(inputs / "exp.yaml"), "--out", str(earlier), "--quiet"]) == 0
    return {"root": root, "out": out, "in": inputs, "earlier": _snapshot(earlier)}


COMMANDS = ["run", "run", "run", "check", "compare", "sweep"]


@pytest.mark.slow
@settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=st.data())
def test_mutated_inputs_keep_the_contract(
    data: st.DataObject,
    workspace: dict[str, Any],
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import voltarm.sim.timing

    monkeypatch.setattr(voltarm.sim.timing, "MAX_TICKS", 20_000)
    monkeypatch.setattr(voltarm.sim.timing, "MAX_PLANT_STEPS", 2_000_000)
    root, out, inputs = workspace["root"], workspace["out"], workspace["in"]
    monkeypatch.chdir(root)
    command = data.draw(st.sampled_from(COMMANDS), label="command")
    exp = inputs / "exp.yaml"
    if command in ("run", "check"):
        _write(exp, data.draw(mutated(_base_config()), label="config"))
        args = [command, str(exp)]
        if command == "run":
            args += ["--out", str(out), "--quiet", "--no-figures", "--no-playback"]
    else:
        _write(exp, _base_config())
        base = _base_compare() if command == "compare" else _base_sweep()
        spec = inputs / "spec.yaml"
        _write(spec, data.draw(mutated(base), label="spec"))
        args = [command, str(spec), "--out", str(out)]
        if command == "sweep":
            args += ["--quiet", "--limit", "0"]  # validation and the folder, no Dask cluster
    try:
        rc = main(args)
    except SystemExit as exc:
        rc = int(exc.code or 0)
    _, err = capsys.readouterr()
    assert rc in (0, 2, 3), err
    assert "Traceback" not in err
    assert len([line for line in err.splitlines() if line.strip()]) <= 4, err
    assert sorted(p.name for p in root.iterdir()) == ["in", "out"]
    assert sorted(p.name for p in inputs.iterdir()) <= ["exp.yaml", "spec.yaml"]
    assert _snapshot(out / "earlier") == workspace["earlier"]
