"""Baselines, plant-side uncertainty, and the compare / sweep studies (on a real local Dask
cluster)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from conftest import CONFIGS
from voltarm.analysis import summary
from voltarm.config import load_config
from voltarm.experiment import Experiment
from voltarm.study import run_point, sweep

VOLATILE = {"wall_time_s", "started", "pid"}


def test_computed_voltage_on_an_exact_model_tracks_below_ten_micrometres() -> None:
    exp = Experiment.build(
        load_config(CONFIGS / "scara_sim1.yaml", ["controller={type: computed_voltage}"])
    )
    result = exp.run()
    err = np.linalg.norm(result["e"], axis=1)
    assert np.max(err[result.t >= 2.0]) < 1e-5  # after the start-up transient


@pytest.mark.parametrize("name", ["task_pd", "sliding_mode", "joint_pid"])
def test_every_baseline_runs_and_tracks(name: str) -> None:
    exp = Experiment.build(load_config(
        CONFIGS / "scara_sim1.yaml", ["duration=2.0", f"controller={{type: {name}}}"]
    ))  # fmt: skip
    metrics = summary(exp.run())
    assert metrics["status"] == "completed" and metrics["tracking_max_last_half_m"] < 2e-2


SOURCES: dict[str, dict[str, Any]] = {
    "payload": {"uncertainty.payload_mass": 1.0},
    "link_mass": {"uncertainty.link_mass_scale": 1.3},
    "motor_R": {"uncertainty.motor_scale": {"R": 1.2}},
    "motor_Km": {"uncertainty.motor_scale": {"Km": 0.8}},
    "viscous": {"uncertainty.viscous_friction": 2.0},
    "coulomb": {"uncertainty.coulomb_friction": 1.0},
}


@pytest.mark.parametrize("source", sorted(SOURCES))
def test_each_uncertainty_changes_the_plant_and_not_the_controller(source: str) -> None:
    nominal = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml"))
    changed = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", updates=SOURCES[source]))
    x = np.array([0.3, 1.2, 0.2, 0.4, -0.3, 0.1, 2.0, -1.0, 0.5])
    v, phi = np.array([5.0, -3.0, 2.0]), np.zeros(3)
    # the plant differs ...
    assert not np.allclose(changed.arm.derivative(x, v, phi), nominal.arm.derivative(x, v, phi))
    # ... the controller's model does not
    q = x[:3]
    c_new, c_old = changed.controller, nominal.controller
    np.testing.assert_array_equal(c_new.robot.mass_matrix(q), c_old.robot.mass_matrix(q))
    np.testing.assert_array_equal(c_new.robot.gravity(q), c_old.robot.gravity(q))
    for p in ("R", "L", "Kb", "Km", "J", "B", "r", "v_max"):
        np.testing.assert_array_equal(getattr(c_new.motors, p), getattr(c_old.motors, p))


def test_payload_adds_its_weight_to_the_quill() -> None:
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml",
                                       updates={"uncertainty.payload_mass": 1.5}))  # fmt: skip
    x = np.array([0.3, 1.2, 0.2, 0, 0, 0, 0, 0, 0])
    # at rest with no current the quill falls with (m3 + payload) g / (m3 + payload + J/r^2)
    qdd3 = exp.arm.derivative(x, np.zeros(3), np.zeros(3))[5]
    assert qdd3 == pytest.approx(3.5 * 9.81 / (3.5 + 2.0), rel=1e-9)


def test_sensor_changes_what_the_controller_sees_not_the_plant() -> None:
    updates = {"uncertainty.sensor": {"noise_q": 1e-4, "quantization": 1e-4, "delay_ticks": 2}}
    nominal = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=0.3"]))
    noisy = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=0.3"], updates))
    x = nominal.x0
    v, phi = np.array([5.0, -3.0, 2.0]), np.zeros(3)
    np.testing.assert_array_equal(
        noisy.arm.derivative(x, v, phi), nominal.arm.derivative(x, v, phi)
    )
    sensor = noisy.sensor
    assert sensor is not None
    sensor.reset()
    q, qd = np.array([0.1, 0.2, 0.3]), np.zeros(3)
    first = sensor.measure(q, qd)[0]
    np.testing.assert_allclose(first / 1e-4, np.round(first / 1e-4), atol=1e-9)  # quantised
    sensor.measure(q + 1.0, qd)
    third = sensor.measure(q + 2.0, qd)[0]
    np.testing.assert_allclose(third, first)  # two ticks late
    a, b = nominal.run(), noisy.run()
    assert not np.array_equal(a["v_cmd"], b["v_cmd"])


def _sweep_spec(tmp_path: Path, bad: bool = False) -> Path:
    spec = {
        "name": "tiny",
        "config": str(CONFIGS / "scara_sim1.yaml"),
        "common": {"duration": 0.2},
        "grid": {"controller.alpha": [0.0, 0.285], "controller.kd": [80.0, -1.0 if bad else 108.0]},
    }
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


@pytest.mark.slow
def test_sweep_on_a_local_dask_cluster_equals_the_runs_one_by_one(tmp_path: Path) -> None:
    study = sweep(_sweep_spec(tmp_path), tmp_path / "out", workers=2, progress=False)
    assert len(study.rows) == 4
    pids = set()
    for row in study.rows:
        point = {"controller.alpha": row["controller.alpha"], "controller.kd": row["controller.kd"]}
        alone = run_point(str(CONFIGS / "scara_sim1.yaml"), {"duration": 0.2, **point})
        for key, value in alone.items():
            if key not in VOLATILE:
                assert row[key] == value, (point, key)
        pids.add(row["pid"])
    import os

    assert os.getpid() not in pids  # the runs ran in the cluster's worker processes
    assert (study.folder / "table.csv").is_file() and (study.folder / "table.md").is_file()
    assert (study.folder / "figures" / "tracking_rms_last_half_m_heatmap.png").is_file()


@pytest.mark.slow
def test_interrupted_sweep_resumes_with_only_the_missing_runs(tmp_path: Path) -> None:
    spec = _sweep_spec(tmp_path)
    first = sweep(spec, tmp_path / "out", workers=1, limit=2, progress=False)
    points_dir = first.folder / "points"
    before = {p.name: p.read_text() for p in points_dir.glob("*.json")}
    assert len(before) == 2 and not (first.folder / "table.csv").exists()
    second = sweep(spec, tmp_path / "out", workers=1, progress=False)
    after = {p.name: p.read_text() for p in points_dir.glob("*.json")}
    assert len(after) == 4 and len(second.rows) == 4
    for name, text in before.items():
        assert after[name] == text  # not run again
    started = {json.loads(t)["started"] for t in after.values()}
    assert len(started) == 4


@pytest.mark.slow
def test_a_run_that_raises_is_recorded_and_the_sweep_goes_on(tmp_path: Path) -> None:
    study = sweep(_sweep_spec(tmp_path, bad=True), tmp_path / "out", workers=1, progress=False)
    failed = [r for r in study.rows if r["status"] != "completed"]
    assert len(study.rows) == 4 and len(failed) == 2
    for row in failed:
        assert row["controller.kd"] == -1.0 and "controller.kd" in row["error"]
    point = {"controller.alpha": 0.0, "controller.kd": -1.0}
    records = [json.loads(f.read_text()) for f in (study.folder / "points").glob("*.json")]
    (record,) = [r for r in records if r["point"] == point]
    assert record["status"] == "failed" and "greater than 0" in record["error"]


@pytest.mark.slow
def test_compare_writes_the_table_and_overlays(tmp_path: Path) -> None:
    spec = {
        "name": "cmp",
        "scenarios": {"s1": {"config": str(CONFIGS / "scara_sim1.yaml"), "set": {"duration": 0.3}}},
        "common": {"uncertainty.payload_mass": 1.0},
        "variants": {"paper": {}, "pd": {"controller": {"type": "task_pd"}}},
    }
    path = tmp_path / "cmp.yaml"
    path.write_text(yaml.safe_dump(spec))
    res = subprocess.run(
        [sys.executable, "-m", "voltarm.cli", "compare", str(path), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    (folder,) = list((tmp_path / "o").iterdir())
    table = (folder / "table.md").read_text()
    assert "| s1 | paper |" in table and "| s1 | pd |" in table
    rows = (folder / "table.csv").read_text().splitlines()
    assert rows[0].startswith("scenario,variant,tracking_rms_m") and len(rows) == 4
    assert rows[-1] == "# 2 completed, 0 diverged, 0 failed"
    tex = (folder / "table.tex").read_text()  # the same rows for a paper (tests/test_figures)
    assert "s1 & paper &" in tex and "s1 & pd &" in tex and "\\bottomrule" in tex
    assert (folder / "figures" / "error_s1.png").is_file()
    assert (folder / "figures" / "voltage_s1.png").is_file()


def test_a_table_marks_the_metrics_of_a_run_that_did_not_complete() -> None:
    from voltarm.studies.table import EARLY_NOTE, markdown_table

    done = {"scenario": "s1", "variant": "paper", "tracking_rms_m": 1.25e-5, "steps": 12000,
            "ticks_planned": 12000, "status": "completed"}  # fmt: skip
    stopped = {"scenario": "s1", "variant": "pd", "tracking_rms_m": 2.5e-3, "steps": 500,
               "ticks_planned": 12000, "status": "failed",
               "reason": "joint2 left its limits"}  # fmt: skip
    table = markdown_table([done, stopped], ["scenario", "variant"])
    lines = table.splitlines()
    assert lines[0].endswith("| ran | status | reason |")
    assert "| s1 | paper | 1.25e-05 |" in lines[2] and "| 100 % | completed |" in lines[2]
    assert (
        "| s1 | pd | (0.0025) |" in lines[3]
        and "| 4.17 % (500 of 12000) | **failed** |" in lines[3]
    )
    assert table.rstrip().endswith(EARLY_NOTE)
    assert EARLY_NOTE not in markdown_table([done], ["scenario", "variant"])
