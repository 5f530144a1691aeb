"""Hostile inputs of issue 18 on the command line: alias bombs, deep nesting, duplicate keys,
values the program cannot use, damaged run folders, huge sweep grids, bad tune options and a
damaged journal.

Each case runs ``voltarm`` in a child process under a 3 GB address-space limit and a per-case
time limit (:mod:`hostile`); the contract is an exit status of 2 (input refused), no traceback,
one line on stderr (or a few of voltarm's own), naming the key and the value.
"""

from __future__ import annotations

import io
import json
import math
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from conftest import CONFIGS, SCARA_MOTORS, SCARA_URDF
from hostile import Case, contract_failures, run_cases
from voltarm.cli import main

DEEP = "[" * 5000 + "]" * 5000


def _bomb(levels: int = 9) -> str:
    """A YAML flow list of ``levels`` anchored lists, each of 9 aliases of the one before:
    under 1 kB, 9^9 (about 4e8) nodes once expanded."""
    items = ["&a0 [" + ", ".join(["x"] * 9) + "]"]
    for i in range(1, levels):
        items.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "[" + ", ".join(items) + "]"


def _base_config() -> dict[str, Any]:
    raw = yaml.safe_load((CONFIGS / "scara_sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(SCARA_URDF)
    raw["motors"] = str(SCARA_MOTORS)
    raw["duration"] = 0.05
    raw["monitor"] = {"path_samples": 20}
    raw["outputs"] = {"figures": False, "playback": False}
    return raw


def _write_inputs(root: Path) -> None:
    base = _base_config()
    (root / "exp.yaml").write_text(yaml.safe_dump(base))
    without = {k: v for k, v in base.items() if k != "disturbance"}
    (root / "bomb.yaml").write_text(yaml.safe_dump(without) + f"disturbance: {_bomb()}\n")
    assert len(_bomb()) < 1000
    (root / "deep.yaml").write_text(yaml.safe_dump(without) + f"disturbance: {DEEP}\n")
    (root / "dup.yaml").write_text(yaml.safe_dump(base) + "duration: 0.1\n")
    motors = SCARA_MOTORS.read_text()
    (root / "m_deep.yaml").write_text(motors + f"extra: {DEEP}\n")
    (root / "m_dup.yaml").write_text(motors + "R: 2.0\n")
    (root / "m_intkey.yaml").write_text(motors + "1: 2.0\n")
    (root / "m_bool.yaml").write_text(motors.replace("R: 1.6", "R: true"))
    (root / "m_tiny.yaml").write_text(motors.replace("L: 4.8e-3", "L: 1.0e-300"))
    sweep = {"name": "sw", "config": "exp.yaml", "grid": {"controller.alpha": [0.0, 0.1]}}
    (root / "sw_bomb.yaml").write_text(
        yaml.safe_dump(sweep) + f"common: {{disturbance: {_bomb()}}}\n"
    )
    values = [round(0.001 * i, 3) for i in range(1, 1001)]
    big = {**sweep, "grid": {k: values for k in ("controller.alpha", "controller.kp", "x.y")}}
    (root / "sw_big.yaml").write_text(yaml.safe_dump(big, default_flow_style=True))
    bad = {**sweep, "common": {"controller.bogus": 1.0}}
    (root / "sw_bad.yaml").write_text(yaml.safe_dump(bad))
    compare = {"name": "cmp", "scenarios": {"s": {"config": "exp.yaml"}}}
    (root / "cmp_bomb.yaml").write_text(
        yaml.safe_dump(compare) + f"variants: {{paper: {{disturbance: {_bomb()}}}}}\n"
    )
    (root / "scen_bin.yaml").write_bytes(bytes(range(256)) * 4)
    (root / "scen_deep.yaml").write_text(f"s1: {{duration: {DEEP}}}\n")


P2P = (
    "trajectory={type: point_to_point, points: [[0.75, 0.55, 0.0], [0.8, 0.6, 0.0], "
    "[0.7, 0.6, 0.0]], segment_duration: [0.01, 0.01, 0.01]}"
)

CONFIG_CASES = [
    Case("alias bomb", ["check", "bomb.yaml"], ["bomb.yaml", "aliases are expanded"]),
    Case("deep config", ["check", "deep.yaml"], ["deep.yaml", "nested deeper than 64"]),
    Case(
        "deep --set",
        ["check", "exp.yaml", "--set", f"trajectory.center={DEEP}"],
        ["--set trajectory.center", "nested deeper than 64"],
    ),
    Case("duplicate key", ["check", "dup.yaml"], ["duplicate key 'duration'", "line"]),
    Case(
        "deep motors",
        ["check", "exp.yaml", "--set", "motors=m_deep.yaml"],
        ["m_deep.yaml", "nested deeper than 64"],
    ),
    Case(
        "duplicate motor key",
        ["check", "exp.yaml", "--set", "motors=m_dup.yaml"],
        ["duplicate key 'R'"],
    ),
    Case(
        "motor int key",
        ["check", "exp.yaml", "--set", "motors=m_intkey.yaml"],
        ["1 is not a parameter name"],
    ),
    Case(
        "motor R: true",
        ["check", "exp.yaml", "--set", "motors=m_bool.yaml"],
        ["'R'", "True is not a number"],
    ),
    Case(
        "motor L 1e-300",
        ["check", "exp.yaml", "--set", "motors=m_tiny.yaml"],
        ["'L'", "1e-300", "1e-09 to 1e+09"],
    ),
    Case(
        "delay 1e9 ticks",
        [
            "run",
            "exp.yaml",
            "--out",
            "out",
            "--quiet",
            "--set",
            "uncertainty.sensor.delay_ticks=1000000000",
        ],
        ["uncertainty.sensor.delay_ticks", "1000000000", "shorter than the run"],
    ),
    Case(
        "record_every 1e30",
        ["run", "exp.yaml", "--out", "out", "--quiet", "--set", f"outputs.record_every={10**30}"],
        ["outputs.record_every", "more than the run's 50 ticks"],
    ),
    Case(
        "period 1e-300",
        ["check", "exp.yaml", "--set", "trajectory.period=1.0e-300"],
        ["trajectory.period", "1e-300", "out of range"],
    ),
    Case(
        "period below 2 T",
        ["check", "exp.yaml", "--set", "trajectory.period=0.0015"],
        ["trajectory.period", "0.0015", "2 T"],
    ),
    Case(
        "friction length",
        ["check", "exp.yaml", "--set", "uncertainty.viscous_friction=[1, 2]"],
        ["uncertainty.viscous_friction", "2 values for 3 joints"],
    ),
    Case(
        "segment durations",
        ["check", "exp.yaml", "--set", P2P],
        ["trajectory.segment_duration", "3 durations for 2 moves"],
    ),
    Case("Kb 1e308", ["check", "exp.yaml", "--set", "motors.Kb=1.0e+308"], ["motors.Kb", "1e+308"]),
    Case("L 1e-300", ["check", "exp.yaml", "--set", "motors.L=1.0e-300"], ["motors.L", "1e-300"]),
    Case(
        "damping 1e308",
        ["check", "exp.yaml", "--set", "controller.damping=1.0e+308"],
        ["controller.damping", "1e+308"],
    ),
    Case(
        "voltage_scale 1e308",
        ["check", "exp.yaml", "--set", "controller.voltage_scale=1e308"],
        ["controller.voltage_scale", "1e+308"],
    ),
]

CONFIG_CASES += [
    Case(
        "info --lock word",
        ["info", str(SCARA_URDF), "--lock", "joint4=abc"],
        ["--lock joint4", "'abc' is not a number"],
    ),
    Case(
        "info --q nan",
        ["info", str(SCARA_URDF), "--lock", "joint4=0", "--q", "1,nan,2"],
        ["--q", "'nan' is not a finite number"],
    ),
    Case(
        "tune --param beyond 1e100",
        [
            "tune",
            "exp.yaml",
            "--trials",
            "1",
            "--out",
            "out",
            "--param",
            "controller.kp=1e-300:1e300:log",
        ],
        ["--param", "LOW and HIGH"],
    ),
]

STUDY_CASES = [
    Case(
        "sweep common bomb",
        ["sweep", "sw_bomb.yaml", "--out", "out", "--limit", "0"],
        ["sw_bomb.yaml", "aliases are expanded"],
    ),
    Case(
        "sweep 1e9 points",
        ["sweep", "sw_big.yaml", "--out", "out", "--limit", "0"],
        ["1000 x 1000 x 1000", "points"],
    ),
    Case(
        "sweep invalid base",
        ["sweep", "sw_bad.yaml", "--out", "out", "--limit", "0"],
        ["every point would fail", "controller.bogus"],
    ),
    Case(
        "compare variant bomb",
        ["compare", "cmp_bomb.yaml", "--out", "out"],
        ["cmp_bomb.yaml", "aliases are expanded"],
    ),
    Case(
        "tune seed 2^32",
        ["tune", "exp.yaml", "--trials", "1", "--out", "out", "--seed", str(2**32)],
        ["--seed", str(2**32)],
    ),
    Case("tune trials 0", ["tune", "exp.yaml", "--trials", "0"], ["--trials", "at least 1"]),
    Case(
        "tune weight nan",
        ["tune", "exp.yaml", "--trials", "1", "--out", "out", "--saturation-weight", "nan"],
        ["--saturation-weight", "nan"],
    ),
    Case(
        "tune binary scenario",
        ["tune", "exp.yaml", "--trials", "1", "--out", "out", "--scenario", "scen_bin.yaml"],
        ["not UTF-8"],
    ),
    Case(
        "tune deep scenario",
        ["tune", "exp.yaml", "--trials", "1", "--out", "out", "--scenario", "scen_deep.yaml"],
        ["scen_deep.yaml", "nested deeper"],
    ),
    Case(
        "tune bad scheduler",
        [
            "tune",
            "exp.yaml",
            "--trials",
            "1",
            "--out",
            "out",
            "--quiet",
            "--scheduler",
            "garbage://x",
        ],
        ["--scheduler", "garbage://x"],
    ),
]


@pytest.mark.slow
def test_hostile_configs_are_refused_in_one_line(tmp_path: Path) -> None:
    _write_inputs(tmp_path)
    results = run_cases(CONFIG_CASES, tmp_path)
    assert not contract_failures(CONFIG_CASES, results), "\n".join(
        contract_failures(CONFIG_CASES, results)
    )
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.slow
def test_hostile_studies_and_tune_options_are_refused_in_one_line(tmp_path: Path) -> None:
    _write_inputs(tmp_path)
    results = run_cases(STUDY_CASES, tmp_path)
    failures = contract_failures(STUDY_CASES, results)
    assert not failures, "\n".join(failures)
    assert "usage" not in results["tune trials 0"]["stderr"]
    # nothing was started: no sweep folder, no tuning's journal
    assert not (tmp_path / "out" / "sw").exists() and not (tmp_path / "out" / "cmp").exists()


# --- damaged run folders ---------------------------------------------------------------------


def _arrays(folder: Path) -> dict[str, np.ndarray]:
    with np.load(folder / "results.npz") as data:
        return {k: data[k] for k in data.files}


def _write_npz(folder: Path, arrays: dict[str, Any], raw: dict[str, bytes] | None = None) -> None:
    with zipfile.ZipFile(folder / "results.npz", "w") as zf:
        for name, array in arrays.items():
            with zf.open(f"{name}.npy", "w") as fh:
                np.lib.format.write_array(fh, np.asanyarray(array), allow_pickle=False)
        for name, data in (raw or {}).items():
            zf.writestr(name, data)


def _header_only(shape: tuple[int, ...]) -> bytes:
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        out, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    return out.getvalue()


def _damage(good: Path, root: Path) -> dict[str, Path]:
    meta = json.loads(str(_arrays(good)["meta"]))
    edits: dict[str, Any] = {
        "meta empty": lambda a: a.update(meta=np.array("")),
        "meta list": lambda a: a.update(meta=np.array("[1, 2]")),
        "meta NaN": lambda a: a.update(meta=np.array("NaN")),
        "record_every 0": lambda a: a.update(
            meta=np.array(json.dumps({**meta, "record_every": 0}))
        ),
        "q missing": lambda a: a.pop("q"),
        "q 1-D": lambda a: a.update(q=a["q"][:, 0]),
        "q NaN": lambda a: a["q"].__setitem__((3, 1), math.nan),
        "10 GB header": lambda a: a.pop("q"),
    }
    folders = {}
    for name, edit in edits.items():
        folder = root / name.replace(" ", "_")
        shutil.copytree(good, folder)
        arrays = _arrays(good)
        edit(arrays)
        raw = {"q.npy": _header_only((1_250_000_000, 1))} if name == "10 GB header" else None
        _write_npz(folder, arrays, raw)
        folders[name] = folder
    for name, file, text in (
        ("summary deep", "summary.json", DEEP),
        ("config deep", "config.yaml", f"a: {DEEP}\n"),
    ):
        folder = root / name.replace(" ", "_")
        shutil.copytree(good, folder)
        (folder / file).write_text(text)
        folders[name] = folder
    return folders


@pytest.mark.slow
def test_damaged_run_folders_are_refused_by_play_and_export(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump(_base_config()))
    assert main(["run", str(exp), "--out", str(tmp_path / "good"), "--quiet"]) == 0
    capsys.readouterr()
    (good,) = (tmp_path / "good").iterdir()
    folders = _damage(good, tmp_path)
    needles = {
        "meta empty": ["metadata", "not valid JSON"],
        "meta list": ["metadata is a list"],
        "meta NaN": ["metadata is a float"],
        "record_every 0": ["record_every is 0"],
        "q missing": ["no signal 'q'"],
        "q 1-D": ["q has shape (50,)"],
        "q NaN": ["not finite"],
        "10 GB header": ["10000000000 bytes", "'q'"],
        "summary deep": ["summary.json", "nested deeper"],
        "config deep": ["config.yaml", "nested deeper"],
    }
    cases = [
        Case(
            f"export {name}",
            ["export", str(folders[name]), "--html", str(tmp_path / "p.html")],
            needles[name],
        )
        for name in folders
    ]
    cases += [
        Case(
            f"play {name}", ["play", str(folders[name]), "--loops", "1"], needles[name], timeout=20
        )
        for name in ("meta list", "10 GB header", "q NaN")
    ]
    cases.append(
        Case(
            "export --html unwritable",
            ["export", str(good), "--html", "/proc/voltarm-test/p.html"],
            ["--html"],
        )
    )
    cases.append(
        Case(
            "export --html read-only",
            ["export", str(good), "--html", "/proc/voltarm-test.html"],
            ["--html"],
        )
    )
    results = run_cases(cases, tmp_path)
    failures = contract_failures(cases, results)
    assert not failures, "\n".join(failures)
    assert not (tmp_path / "p.html").exists()


@pytest.mark.slow
def test_a_journal_ending_in_a_partial_line_is_repaired(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump(_base_config()))
    args = [
        "tune",
        str(exp),
        "--out",
        str(tmp_path / "out"),
        "--workers",
        "1",
        "--quiet",
        "--param",
        "controller.kp=100:1000:log",
    ]
    assert main([*args, "--trials", "1"]) == 0
    capsys.readouterr()
    journal = tmp_path / "out" / "scara_sim1" / "study.journal"
    whole = journal.read_bytes()
    with journal.open("ab") as fh:  # what kill -9 in the middle of an append leaves
        fh.write(b'{"op_code": 5, "worker_id": "a", "trial_id": 1, "par')
    cases = [Case("resume", [*args, "--trials", "2"], ["partial entry", "cut back"], rc=(0,))]
    results = run_cases(cases, tmp_path)
    failures = contract_failures(cases, results)
    assert not failures, "\n".join(failures)
    assert journal.read_bytes().startswith(whole)
    trials = (tmp_path / "out" / "scara_sim1" / "trials.csv").read_text().splitlines()
    assert len(trials) == 1 + 2  # the header and two trials
    # a complete line that is not JSON is refused in one line, not guessed at
    with journal.open("ab") as fh:
        fh.write(b"[1, 2]\n")
    cases = [Case("damaged", [*args, "--trials", "3"], ["study.journal line", "damaged"])]
    results = run_cases(cases, tmp_path)
    failures = contract_failures(cases, results)
    assert not failures, "\n".join(failures)
