"""The tuner, ``voltarm tune``: Optuna over the gains with its trials on a real local Dask cluster,
on Simulation 1 cut to half a second."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import CONFIGS
from voltarm.cli import main
from voltarm.config import load_config
from voltarm.errors import ConfigError
from voltarm.tune import (
    PENALTY,
    STUDY_NAME,
    Objective,
    ParamSpec,
    default_params,
    parse_scenarios,
)

SIM1 = str(CONFIGS / "scara_sim1.yaml")
SHORT = ["--set", "duration=0.5", "--set", "outputs.playback=false", "--quiet"]


def _trials(folder: Path) -> list[dict[str, str]]:
    with (folder / "trials.csv").open() as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Four trials on two workers, through the command line."""
    out = tmp_path_factory.mktemp("tune")
    code = main(["tune", SIM1, "--trials", "4", "--workers", "2", "--out", str(out), *SHORT])
    assert code == 0
    return out / "scara_sim1"


@pytest.mark.slow
def test_tune_writes_a_runnable_tuned_experiment_no_worse_than_the_start(
    tuned: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rows = _trials(tuned)
    assert [int(r["number"]) for r in rows] == [0, 1, 2, 3]
    assert all(r["status"] == "completed" for r in rows)
    first = rows[0]
    assert first["start"] == "True"
    assert float(first["controller.kp"]) == 388.0  # the config's values are the first trial
    assert float(first["controller.kd"]) == 108.0
    assert float(first["controller.alpha"]) == 0.285
    values = [float(r["value"]) for r in rows]
    best = min(values)
    assert best <= values[0]
    assert float(first["value"]) == float(first["tracking_rms_last_half_m"])  # no saturation
    assert (tuned / "figures" / "search.png").stat().st_size > 10_000
    assert (tuned / "start.yaml").is_file() and (tuned / "study.journal").is_file()

    # tuned.yaml is an experiment `voltarm run` accepts, and reproduces the best trial
    text = (tuned / "tuned.yaml").read_text()
    assert text.startswith("# Tuned by voltarm tune")
    raw = yaml.safe_load(text)
    best_row = rows[values.index(best)]
    for key in ("kp", "kd", "alpha"):
        assert raw["controller"][key] == float(best_row[f"controller.{key}"])
    assert raw["duration"] == 0.5 and Path(raw["robot"]["urdf"]).is_absolute()
    capsys.readouterr()
    code = main(["run", str(tuned / "tuned.yaml"), "--out", str(tmp_path), "--quiet",
                 "--no-playback", "--no-figures"])  # fmt: skip
    assert code == 0
    (run,) = list(tmp_path.iterdir())
    summary = json.loads((run / "summary.json").read_text())
    value, status, _ = Objective().run_value(summary)
    assert status == "completed"
    assert value == pytest.approx(best, rel=1e-9) and value <= values[0]


@pytest.mark.slow
def test_rerun_resumes_the_study_and_reruns_a_trial_left_running(
    tuned: Path, tmp_path: Path
) -> None:
    import optuna

    folder = tmp_path / "scara_sim1"
    shutil.copytree(tuned, folder)
    before = (folder / "trials.csv").read_text().splitlines()
    # an interrupted session: a trial asked and never told
    from voltarm.studies.tune_journal import journal_storage

    study = optuna.load_study(
        study_name=STUDY_NAME, storage=journal_storage(folder / "study.journal")
    )
    stale = study.ask()
    spec = ParamSpec("controller.kp", 38.8, 3880.0, log=True)
    stale_kp = spec.suggest(stale)
    del study

    code = main(["tune", SIM1, "--trials", "6", "--workers", "2", "--out", str(tmp_path), *SHORT])
    assert code == 0
    rows = _trials(folder)
    after = (folder / "trials.csv").read_text().splitlines()
    assert after[: len(before)] == before  # the first trials are unchanged
    # six trials told (a short horizon's high-gain trial may honestly be "diverged")
    finished = [r for r in rows if r["value"] != ""]
    assert len(finished) == 6 and all(r["status"] in ("completed", "diverged") for r in finished)
    assert rows[4]["status"] == "interrupted" and rows[4]["value"] == ""
    rerun = [r for r in rows[5:] if float(r["controller.kp"]) == stale_kp]
    assert len(rerun) == 1 and rerun[0]["value"] != ""
    assert min(float(r["value"]) for r in rows if r["value"]) <= float(rows[0]["value"])


@pytest.mark.slow
def test_a_different_problem_in_the_same_folder_is_refused(
    tuned: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copytree(tuned, tmp_path / "scara_sim1")
    capsys.readouterr()
    args = ["tune", SIM1, "--trials", "5", "--out", str(tmp_path), "--quiet"]
    assert main([*args, "--set", "duration=0.6"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "different problem (changed: config)" in err[0]
    assert len(_trials(tmp_path / "scara_sim1")) == 4  # nothing ran


@pytest.mark.parametrize(
    ("param", "message"),
    [
        ("controller.kq=1:10", "no such key in"),
        ("controller.kp=5000:10", "LOW must be below HIGH"),
        ("controller.kp=0:1000:log", "a log range needs LOW > 0"),
        ("controller.kp=500:1000", "outside the range"),
        ("controller.premise=0:1", "not a number"),
        ("controller.kp=1:1000:cubic", "unknown option 'cubic'"),
        ("controller.kp", "expected KEY=LOW:HIGH"),
    ],
)
def test_a_bad_param_is_a_one_line_error_with_exit_2(
    param: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["tune", SIM1, "--trials", "2", "--out", str(tmp_path), "--param", param])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("voltarm: error: ")
    assert message in err[0]
    assert not list(tmp_path.iterdir())  # refused before anything was written


@pytest.mark.slow
def test_failed_runs_are_recorded_and_robust_scenarios_take_the_worst(tmp_path: Path) -> None:
    # jacobian_scale must be > 0: most of the range makes the run fail at validation
    code = main([
        "tune", SIM1, "--trials", "5", "--workers", "2", "--out", str(tmp_path), *SHORT,
        "--param", "controller.jacobian_scale=-10:1", "--param", "controller.kp=100:1000:log",
        "--scenario", "uncertainty.payload_mass=1.0",
        "--scenario", "uncertainty.motor_scale={R: 1.2, Km: 0.9},uncertainty.viscous_friction=1",
    ])  # fmt: skip
    assert code == 0
    rows = _trials(tmp_path / "scara_sim1")
    assert len(rows) == 5
    failed = [r for r in rows if r["status"] == "failed"]
    assert failed and len(failed) < 5
    for row in failed:
        assert float(row["controller.jacobian_scale"]) <= 0
        assert float(row["value"]) == PENALTY and "jacobian_scale" in row["error"]
    for row in rows:
        worst = max(float(row["s1.value"]), float(row["s2.value"]))
        assert float(row["value"]) == worst
    assert rows[0]["start"] == "True" and float(rows[0]["controller.jacobian_scale"]) == 0.8
    assert float(rows[0]["s1.tracking_rms_last_half_m"]) != float(
        rows[0]["s2.tracking_rms_last_half_m"]
    )
    tuned = yaml.safe_load((tmp_path / "scara_sim1" / "tuned.yaml").read_text())
    assert tuned["controller"]["jacobian_scale"] > 0
    assert "payload_mass" not in tuned.get("uncertainty", {})  # scenarios are not the experiment


# --- the pieces ------------------------------------------------------------------------------


def test_objective_penalises_saturation_failures_and_non_finite_metrics() -> None:
    obj = Objective(saturation_weight=2.0)
    ok = {"status": "completed", "tracking_rms_last_half_m": 1e-3, "saturation_fraction": 0.5}
    assert obj.run_value(ok) == (pytest.approx(2e-3), "completed", "")
    pose = {**ok, "orientation_rms_last_half_rad": 1e-3}
    assert obj.run_value(pose)[0] == pytest.approx(4e-3)
    for status in ("failed", "diverged"):
        value, got, error = obj.run_value({**ok, "status": status, "error": "boom"})
        assert (value, got, error) == (PENALTY, status, "boom")
    for bad in (math.nan, math.inf, None):
        value, status, error = obj.run_value({**ok, "tracking_rms_last_half_m": bad})
        assert value == PENALTY and status == "failed" and "not a finite number" in error
    assert obj.run_value({"status": "completed"})[0] == PENALTY  # no metrics at all
    assert math.isfinite(obj.run_value({**ok, "tracking_rms_last_half_m": 1e308})[0])
    assert Objective().combine([1.0, 3.0]) == 3.0
    assert Objective(aggregate="mean").combine([1.0, 3.0]) == 2.0


def test_param_specs_and_defaults() -> None:
    spec = ParamSpec.parse("controller.alpha = 1e-3:1:log:zero")
    assert spec == ParamSpec("controller.alpha", 1e-3, 1.0, log=True, zero=True)
    assert spec.contains(0.0) and not spec.contains(2.0)
    assert spec.search_low == pytest.approx(1e-4)  # one more decade, which stands for 0
    (zero,) = spec.fixed(0.0).values()
    assert 1e-4 < zero < 1e-3 and spec.value_of(zero) == 0.0
    assert spec.fixed(0.1) == {"controller.alpha": 0.1} and spec.value_of(0.1) == 0.1
    with pytest.raises(ConfigError, match=":zero needs LOW > 0"):
        ParamSpec.parse("controller.alpha=0:1:zero")
    assert ParamSpec.parse(spec.text) == spec
    with pytest.raises(ConfigError, match="LOW and HIGH must be numbers"):
        ParamSpec.parse("controller.kp=a:b")
    specs = default_params(load_config(SIM1))
    assert [s.text for s in specs] == [
        "controller.kp=38.8:3880:log",
        "controller.kd=10.8:1080:log",
        "controller.alpha=0.0285:2:log:zero",  # a decade each side of 0.285, below 2
    ]
    pd = default_params(load_config(SIM1, ["controller={type: task_pd}"]))
    assert [s.key for s in pd] == ["controller.kp", "controller.kd"]  # no alpha in task_pd


def test_scenarios_inline_and_from_a_file(tmp_path: Path) -> None:
    inline = parse_scenarios(
        ["uncertainty.payload_mass=1.0,uncertainty.motor_scale={R: 1.2, L: 1}"]
    )
    assert inline == {
        "s1": {"uncertainty.payload_mass": 1.0, "uncertainty.motor_scale": {"R": 1.2, "L": 1}}
    }
    path = tmp_path / "scen.yaml"
    path.write_text(
        "heavy: {uncertainty.payload_mass: 2.0}\nhot: {uncertainty.motor_scale: {R: 1.3}}\n"
    )
    assert list(parse_scenarios([str(path)])) == ["heavy", "hot"]
    assert parse_scenarios([]) == {"nominal": {}}
    with pytest.raises(ConfigError, match="is not KEY=VALUE"):
        parse_scenarios(["uncertainty.payload_mass"])


def test_a_command_beyond_v_max_counts_as_saturation() -> None:
    obj = Objective(saturation_weight=1.0)
    base = {"status": "completed", "tracking_rms_last_half_m": 1e-3, "saturation_fraction": 0.0}
    assert obj.run_value({**base, "voltage_ratio_max_after_100ms": 0.9})[0] == pytest.approx(1e-3)
    # 431 V asked of a 40 V amplifier: 9.8 times over, whatever share of ticks clipped
    over = obj.run_value({**base, "voltage_ratio_max_after_100ms": 431 / 40})[0]
    assert over == pytest.approx(1e-3 * (1 + 431 / 40 - 1))
    # a run of 0.1 s has no command after the start: nothing to count, not a failure
    assert obj.run_value({**base, "voltage_ratio_max_after_100ms": None})[0] == pytest.approx(1e-3)


def test_the_default_ranges_are_centred_on_auto(tmp_path: Path) -> None:
    config = tmp_path / "auto.yaml"
    raw = yaml.safe_load(Path(SIM1).read_text())
    raw["robot"]["urdf"] = str(CONFIGS / raw["robot"]["urdf"])
    raw["motors"] = str(CONFIGS / raw["motors"])
    raw["controller"] = {"type": "fuzzy_task_space", "gains": "auto", "jacobian_scale": 0.8}
    config.write_text(yaml.safe_dump(raw))
    specs = {s.key: s for s in default_params(load_config(config))}
    from voltarm.control.design import AutoGains
    from voltarm.experiment import Experiment

    chosen = Experiment.build(load_config(config)).auto
    assert isinstance(chosen, AutoGains)
    for key, value in (("kp", chosen.kp), ("kd", chosen.kd), ("alpha", chosen.alpha)):
        spec = specs[f"controller.{key}"]
        assert spec.log and spec.low == pytest.approx(value / 10) and spec.contains(value)
        assert spec.high == pytest.approx(min(value * 10, 2.0) if key == "alpha" else value * 10)
    assert specs["controller.alpha"].zero


@pytest.mark.slow
def test_when_no_trial_completes_no_tuned_yaml_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # every kd of this range drives the SCARA's loop into the amplifier's limits: diverged
    code = main(["tune", SIM1, "--trials", "3", "--workers", "1", "--out", str(tmp_path), *SHORT,
                 "--set", "duration=1", "--set", "controller.kd=4000",
                 "--param", "controller.kd=3000:6000:log"])  # fmt: skip
    err = capsys.readouterr().err
    folder = tmp_path / "scara_sim1"
    rows = _trials(folder)
    assert code == 3 and len(rows) == 3
    assert all(r["status"] != "completed" for r in rows)
    assert not (folder / "tuned.yaml").exists()
    status = rows[0]["status"]
    assert f"no trial of 3 completed (3 {status}" in err or "no trial of 3 completed" in err
    assert "no tuned.yaml written" in err


def test_the_search_figures_legend_hides_no_trial() -> None:
    """A failed trial's penalty is the highest point of the search figure, at the upper right
    where a legend inside the axes sat: no marker may lie under the legend."""
    from voltarm.analysis.plots import search_figure

    rows = [{"number": i, "value": 1e-4 * (1.0 + 0.1 * i), "status": "completed"}
            for i in range(9)]  # fmt: skip
    rows[0]["start"] = True
    rows.append({"number": 9, "value": 1.0, "status": "failed"})  # the penalty, last
    fig = search_figure(rows)
    fig.draw_without_rendering()  # the layout, as savefig makes it
    (ax,) = fig.axes
    legend = fig.legends[0] if fig.legends else ax.get_legend()  # the figure's or the axes'
    assert legend is not None
    box = legend.get_window_extent()
    xy = np.array([(r["number"], r["value"]) for r in rows], dtype=float)
    points = ax.transData.transform(xy)
    covered = [r["number"] for r, (x, y) in zip(rows, points, strict=True)
               if box.x0 <= x <= box.x1 and box.y0 <= y <= box.y1]  # fmt: skip
    assert covered == [], f"trials {covered} under the legend"
    labels = [t.get_text() for t in legend.get_texts()]
    assert "failed run (penalty)" in labels and "best so far" in labels
