"""YAML experiments and the `voltarm run` command: errors, run folders, every shipped config."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import CONFIGS
from voltarm.config import load_config
from voltarm.errors import ConfigError
from voltarm.experiment import Experiment
from voltarm.runs import load_run

SHIPPED = sorted(p for p in CONFIGS.glob("*.yaml") if not p.stem.startswith(("compare_", "sweep_")))
STUDIES = sorted(p for p in CONFIGS.glob("*.yaml") if p.stem.startswith(("compare_", "sweep_")))


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "voltarm.cli", *args],
        capture_output=True, text=True, timeout=300, cwd=cwd,
    )  # fmt: skip


def _write(tmp_path: Path, mutate: dict | None = None, drop: str | None = None) -> Path:
    raw = yaml.safe_load((CONFIGS / "scara_sim1.yaml").read_text())
    raw["robot"]["urdf"] = str((CONFIGS / raw["robot"]["urdf"]).resolve())
    raw["motors"] = str((CONFIGS / raw["motors"]).resolve())
    for key, value in (mutate or {}).items():
        node = raw
        *parents, last = key.split(".")
        for p in parents:
            node = node[p]
        node[last] = value
    if drop:
        del raw[drop]
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize("config", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_config_runs_a_short_horizon(config: Path) -> None:
    loaded = load_config(config, ["duration=0.2"])
    res = Experiment.build(loaded).run()
    assert res.completed and len(res) == 200
    assert np.all(np.isfinite(res["q"]))
    assert np.linalg.norm(res["e"][-1]) < 5e-3


def test_unknown_key_names_its_full_path(tmp_path: Path) -> None:
    path = _write(tmp_path, {"controller.kpp": 3.0})
    with pytest.raises(ConfigError) as info:
        load_config(path)
    msg = str(info.value)
    assert "controller.kpp: unknown key" in msg and "valid keys:" in msg and "kp" in msg
    path = _write(tmp_path, {"trajectory.radiuss": 0.1})
    with pytest.raises(
        ConfigError, match=r"trajectory\.radiuss: unknown key \(valid keys: "
    ) as info:
        load_config(path)
    assert "type" in str(info.value) and "radius" in str(info.value)
    path = _write(tmp_path, {"robot.initial.seed": [0, 1, 0]})
    with pytest.raises(ConfigError, match=r"robot\.initial\.seed: unknown key.*ik_seed"):
        load_config(path)


def test_wrong_type_names_its_path(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"trajectory\.radius: .*number.*got 'big'"):
        load_config(_write(tmp_path, {"trajectory.radius": "big"}))
    with pytest.raises(ConfigError, match=r"controller\.alpha: .*greater than or equal to 0"):
        load_config(_write(tmp_path, {"controller.alpha": -1.0}))
    with pytest.raises(ConfigError, match=r"duration: required key is missing"):
        load_config(_write(tmp_path, drop="duration"))


@pytest.mark.slow
def test_missing_urdf_and_bad_sampling_period(tmp_path: Path) -> None:
    res = _cli("run", str(_write(tmp_path, {"robot.urdf": "nowhere/arm.urdf"})), "--quiet")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("voltarm:")]
    assert len(errors) == 1 and "URDF not found" in errors[0] and "nowhere/arm.urdf" in errors[0]
    res = _cli("run", str(_write(tmp_path, {"sampling_period": 0.0})), "--quiet")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "sampling_period: Input should be greater than 0 (got 0.0)" in res.stderr


@pytest.mark.slow
@pytest.mark.parametrize(
    "override, words",
    [
        ("controller.kpp=3", "controller.kpp: unknown key"),
        ("trajectory.radius=[1, 2]", "trajectory.radius: Input should be a valid number"),
        ("controller.type=pid9", "unknown controller 'pid9'; valid types: computed_voltage, fuzzy"),
        ("sampling_period=-0.001", "sampling_period: Input should be greater than 0"),
    ],
)
def test_cli_config_errors_are_one_line(override: str, words: str, tmp_path: Path) -> None:
    res = _cli("run", str(CONFIGS / "scara_sim1.yaml"), "--set", override, "--out", str(tmp_path))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("voltarm: error:") and words in lines[0]
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.slow
def test_run_writes_a_new_folder_each_time(tmp_path: Path) -> None:
    args = ("run", str(CONFIGS / "scara_sim2.yaml"), "--out", str(tmp_path), "--quiet")
    first = _cli(*args, "--set", "duration=0.3")
    assert first.returncode == 0, first.stderr
    second = _cli(*args, "--set", "duration=0.3", "--no-figures")
    assert second.returncode == 0, second.stderr
    folders = sorted(p for p in tmp_path.iterdir())
    assert len(folders) == 2 and not [p for p in folders if p.name.startswith(".")]
    run = next(p for p in folders if (p / "figures").is_dir())
    names = {p.name for p in (run / "figures").iterdir()}
    assert names == {
        f"{name}.png"
        for name in ("voltages", "currents", "joints", "path_xy", "z", "tracking_error",
                     "task_error", "consequents", "estimator")
    }  # fmt: skip
    summary = json.loads((run / "summary.json").read_text())
    for key in (
        "tracking_rms_m", "tracking_rms_last_half_m", "tracking_max_last_half_m",
        "voltage_max_abs_v", "saturation_fraction", "energy_j", "steps", "wall_time_s",
    ):  # fmt: skip
        assert key in summary
    assert summary["steps"] == 300 and summary["status"] == "completed"
    resolved = yaml.safe_load((run / "config.yaml").read_text())
    assert resolved["duration"] == 0.3 and resolved["controller"]["kp"] == 380.0
    result, _ = load_run(run)
    assert len(result) == 300
    assert "tracking_rms_m" in first.stdout and "run folder:" in first.stdout


@pytest.mark.slow
def test_failed_run_keeps_its_record_and_leaves_earlier_runs_alone(tmp_path: Path) -> None:
    ok = _cli("run", str(CONFIGS / "scara_sim1.yaml"), "--out", str(tmp_path), "--quiet",
              "--set", "duration=0.2", "--no-figures")  # fmt: skip
    assert ok.returncode == 0
    earlier = next(tmp_path.iterdir())
    before = {p.name: p.read_bytes() for p in earlier.rglob("*") if p.is_file()}
    # The quill cannot reach 0.3 m below its travel: the run leaves the joint limits.
    bad = _cli(
        "run", str(CONFIGS / "scara_sim1.yaml"), "--out", str(tmp_path), "--quiet",
        "--set", "duration=2.0", "--set", "robot.initial={q: [0.2, 1.4, 0.39]}",
        "--set", "monitor.check_path=false",  # let it start: the run itself must stop
        "--set", "trajectory={type: line, start: [0.65, 0.65, -0.19], end: [0.65, 0.65, -0.5], "
        "duration: 1.0}",
    )  # fmt: skip
    assert bad.returncode == 2, bad.stdout + bad.stderr
    assert "Traceback" not in bad.stderr and "left its limits" in bad.stderr
    failed = [p for p in tmp_path.iterdir() if p.name.endswith("-failed")]
    assert len(failed) == 1
    summary = json.loads((failed[0] / "summary.json").read_text())
    assert summary["status"] == "failed" and "joint3" in summary["error"]
    assert {p.name: p.read_bytes() for p in earlier.rglob("*") if p.is_file()} == before


@pytest.mark.slow
@pytest.mark.parametrize("spec", STUDIES, ids=[p.stem for p in STUDIES])
def test_every_shipped_study_runs_a_short_horizon(spec: Path, tmp_path: Path) -> None:
    raw = yaml.safe_load(spec.read_text())
    raw["common"] = {**raw.get("common", {}), "duration": 0.2}
    for scenario in raw.get("scenarios", {}).values():
        scenario["config"] = str(CONFIGS / scenario["config"])
    if "config" in raw:
        raw["config"] = str(CONFIGS / raw["config"])
    if "samples" in raw:  # a Monte Carlo study: a few of its samples
        raw["samples"]["n"] = 2
    short = tmp_path / spec.name
    short.write_text(yaml.safe_dump(raw))
    command = spec.stem.split("_")[0]
    extra = ["--workers", "2", "--quiet"] if command == "sweep" else []
    res = _cli(command, str(short), "--out", str(tmp_path / "out"), *extra)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "completed" in res.stdout and "failed |" not in res.stdout
