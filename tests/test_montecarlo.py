"""Monte Carlo studies (a sweep with ``samples:``): the draws against their closed forms and
against themselves, the Wilson interval against textbook values and SciPy, a small study end
to end through the command line, its resume, and the refusals of a bad spec."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from scipy import stats
from scipy.stats import qmc

from cli_helpers import SCARA, main_of, one_line_error
from conftest import ROOT
from voltarm.studies.montecarlo import wilson_interval
from voltarm.studies.points import ProductPoints
from voltarm.studies.samples import SamplePoints, transform, unit_sample

KEYS: dict[str, tuple[str, tuple[Any, ...]]] = {
    "a": ("uniform", (2.0, 5.0)),
    "b": ("normal", (1.0, 0.1)),
    "c": ("loguniform", (0.5, 2.0)),
    "d": ("choice", ("x", "y", "z")),
}


def _values(points: SamplePoints) -> list[dict[str, Any]]:
    return list(points)


@pytest.mark.parametrize("method", ["random", "sobol"])
def test_draws_are_reproducible_for_a_seed_and_differ_between_seeds(method: str) -> None:
    first = _values(SamplePoints(64, 7, method, KEYS))  # type: ignore[arg-type]
    again = _values(SamplePoints(64, 7, method, KEYS))  # type: ignore[arg-type]
    other = _values(SamplePoints(64, 8, method, KEYS))  # type: ignore[arg-type]
    assert first == again
    assert [p["a"] for p in first] != [p["a"] for p in other]
    assert all(p["a"] != q["a"] for p, q in zip(first, other, strict=True))
    # prefix-stable: a study resumed with a larger n keeps the samples it ran
    longer = _values(SamplePoints(100, 7, method, KEYS))  # type: ignore[arg-type]
    assert longer[:64] == first
    assert [p["sample"] for p in first] == list(range(64))
    # the order the keys are written in does not change the draw
    backwards = SamplePoints(64, 7, method, dict(reversed(KEYS.items())))  # type: ignore[arg-type]
    assert [{k: p[k] for k in KEYS} for p in backwards] == [{k: p[k] for k in KEYS} for p in first]


def test_a_sobol_sample_is_balanced() -> None:
    n, d = 256, 4
    sobol = unit_sample(n, d, 3, "sobol")
    rand = unit_sample(n, d, 3, "random")
    for j in range(d):
        # a scrambled Sobol' sample of 2^m points puts one point in each of the n equal
        # intervals of every coordinate: its KS distance to the uniform is at most 1/n
        assert np.array_equal(np.sort(np.floor(sobol[:, j] * n)), np.arange(n))
        assert stats.kstest(sobol[:, j], "uniform").statistic <= 1.0 / n + 1e-12
        assert stats.kstest(rand[:, j], "uniform").pvalue > 1e-3  # uniform, not balanced
    assert qmc.discrepancy(sobol) < 0.5 * qmc.discrepancy(rand)
    # the sample draws are scipy's own sequence
    ref = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(3)).random_base2(8)
    np.testing.assert_array_equal(sobol, ref)


def test_each_distribution_has_its_closed_form_mean_and_sd() -> None:
    n = 200_000
    u = unit_sample(n, 1, 11, "random")[:, 0]
    lo, hi = 2.0, 5.0
    checks = {
        "uniform": ((lo, hi), (lo + hi) / 2, (hi - lo) / math.sqrt(12)),
        "normal": ((1.0, 0.1), 1.0, 0.1),
    }
    a, b = 0.5, 2.0
    log_mean = (b - a) / math.log(b / a)
    log_second = (b * b - a * a) / (2 * math.log(b / a))
    checks["loguniform"] = ((a, b), log_mean, math.sqrt(log_second - log_mean**2))
    for kind, (args, mean, sd) in checks.items():
        x = np.array(transform(kind, args, u))
        assert abs(x.mean() - mean) < 5 * sd / math.sqrt(n), kind
        assert abs(x.std() - sd) < 0.01 * sd, kind
    y = np.array(transform("loguniform", (a, b), u))
    assert y.min() >= a and y.max() <= b
    # log-uniform: ln x uniform between ln a and ln b
    assert stats.kstest(np.log(y), "uniform", args=(math.log(a), math.log(b / a))).pvalue > 1e-3
    picks = transform("choice", ["x", "y", "z"], u)
    shares = np.array([picks.count(v) for v in "xyz"]) / n
    assert np.all(np.abs(shares - 1 / 3) < 5 * math.sqrt(2 / 9 / n))


def test_a_normal_draw_is_finite_at_the_ends_of_the_unit_interval() -> None:
    x = transform("normal", (0.0, 1.0), np.array([0.0, 1.0 - 2.0**-53]))
    assert all(math.isfinite(v) for v in x) and x[0] < -8 and x[1] > 8


@pytest.mark.parametrize(
    ("k", "n", "low", "high"),
    [
        # hand-computed: (k + z^2/2 -+ z sqrt(k(n-k)/n + z^2/4)) / (n + z^2), z = 1.959964
        (0, 10, 0.0, 3.841459 / 13.841459),
        (5, 10, 0.236593, 0.763407),
        (10, 10, 10.0 / 13.841459, 1.0),
        # Newcombe (1998), Statistics in Medicine 17, 857-872, Table I, method 3 (Wilson)
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ],
)
def test_wilson_interval_against_closed_form_and_textbook_values(
    k: int, n: int, low: float, high: float
) -> None:
    got = wilson_interval(k, n)
    assert got == pytest.approx((low, high), abs=6e-5)
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert got == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_wilson_interval_refuses_an_impossible_count() -> None:
    with pytest.raises(ValueError, match="0 <= k <= n"):
        wilson_interval(11, 10)


def test_product_points_index_as_they_iterate() -> None:
    samples = SamplePoints(5, 0, "random", {"a": ("uniform", (0.0, 1.0))})
    variants = [{"variant": "p"}, {"variant": "q"}]
    points = ProductPoints([samples, variants], columns=[1, 0])
    listed = list(points)
    assert len(points) == 10 and [points[i] for i in range(10)] == listed
    assert list(listed[0]) == ["variant", "sample", "a"]
    assert [p["variant"] for p in listed[:4]] == ["p", "q", "p", "q"]  # samples vary slowest
    assert listed[0]["a"] == listed[1]["a"] and listed[1]["a"] != listed[2]["a"]


def _spec(tmp_path: Path, **changes: Any) -> Path:
    spec: dict[str, Any] = {
        "name": "mc",
        "config": str(SCARA),
        "common": {"duration": 0.2},
        "samples": {"n": 6, "seed": 0, "method": "random",
                    "keys": {"uncertainty.payload_mass": {"uniform": [0.0, 3.0]},
                             "controller.kp": {"loguniform": [200.0, 800.0]}}},
        "success": {"metric": "tracking_rms_m", "below": 1.0e-3},
    }  # fmt: skip
    for key, value in changes.items():
        spec[key] = value
    path = tmp_path / "mc.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.mark.parametrize(
    ("samples", "needle"),
    [
        ({"n": 6, "keys": {"uncertainty.payload_mass": {"gauss": [0, 1]}}},
         "samples.keys.uncertainty.payload_mass: unknown distribution 'gauss'"),
        ({"n": 6, "keys": {"uncertainty.payload_mass": {"uniform": [2.0, 1.0]}}},
         "samples.keys.uncertainty.payload_mass: uniform: [lo, hi] needs lo < hi"),
        ({"n": 6, "keys": {"uncertainty.payload_mass": {"uniform": [1.0, 1.0]}}},
         "samples.keys.uncertainty.payload_mass: uniform: [lo, hi] needs lo < hi"),
        ({"n": 6, "keys": {"uncertainty.motor_scale.R": {"loguniform": [0.0, 1.2]}}},
         "samples.keys.uncertainty.motor_scale.R: loguniform: [lo, hi] needs 0 < lo"),
        ({"n": 6, "keys": {"uncertainty.motor_scale.R": {"loguniform": [-1.0, 1.2]}}},
         "samples.keys.uncertainty.motor_scale.R: loguniform: [lo, hi] needs 0 < lo"),
        ({"n": 6, "keys": {"uncertainty.link_mass_scale": {"normal": [1.0, 0.0]}}},
         "samples.keys.uncertainty.link_mass_scale: normal: [mean, sd] needs sd > 0"),
        ({"n": 6, "keys": {"uncertainty.link_mass_scale": {"normal": [1.0, -0.1]}}},
         "samples.keys.uncertainty.link_mass_scale: normal: [mean, sd] needs sd > 0"),
        ({"n": 6, "keys": {"controller.kp": {"choice": []}}},
         "samples.keys.controller.kp: choice: no values"),
        ({"n": 0, "keys": {"controller.kp": {"choice": [1.0]}}},
         "samples.n: Input should be greater than or equal to 1"),
        ({"n": 10**9, "keys": {"controller.kp": {"choice": [1.0]}}},
         "samples.n: Input should be less than or equal to 1000000"),
        ({"n": 6, "method": "halton", "keys": {"controller.kp": {"choice": [1.0]}}},
         "samples.method"),
        ({"n": 6, "keys": {}}, "samples: keys: give at least one key"),
        # keys that are not keys of the experiment, refused before any folder
        ({"n": 6, "keys": {"uncertainty.payload_mas": {"uniform": [0.0, 1.0]}}},
         "samples.keys.uncertainty.payload_mas: not a key of the experiment"),
        ({"n": 6, "keys": {"controller.kpp": {"uniform": [1.0, 2.0]}}},
         "samples.keys.controller.kpp: not a key of the experiment"),
        ({"n": 6, "keys": {"uncertainty.motor_scale.Q": {"uniform": [1.0, 2.0]}}},
         "samples.keys.uncertainty.motor_scale.Q: not a key of the experiment"),
        ({"n": 6, "keys": {"uncertainty.payload_mass": {"uniform": [-1.0, 1.0]}}},
         "samples.keys.uncertainty.payload_mass: -1.0 (its low bound) does not build"),
    ],
)  # fmt: skip
def test_bad_samples_are_refused_in_one_line_naming_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], samples: dict[str, Any], needle: str
) -> None:
    path = _spec(tmp_path, samples=samples)
    rc, _, err = main_of(capsys, "sweep", str(path), "--out", str(tmp_path / "o"), "--quiet")
    one_line_error(rc, err, needle)
    assert not (tmp_path / "o" / "mc").exists()


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"success": {"metric": "tracking_maxx", "below": 1.0}}, "unknown metric 'tracking_maxx'"),
        ({"success": {"metric": "tracking_rms_m"}}, "give one bound"),
        ({"success": {"metric": "tracking_rms_m", "below": 1.0, "above": 0.0}}, "give one bound"),
        ({"variants": {"pd": {"controller": {"type": "task_pd", "premise": "auto"}}}},
         "variants.pd: does not build"),
        ({"grid": {"controller.kp": [300.0]}}, "samples.keys.controller.kp: also a grid key"),
        ({"random": {"samples": 2, "ranges": {"controller.kd": [1.0, 2.0]}}},
         "either random or samples"),
    ],
)  # fmt: skip
def test_bad_study_parts_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], changes: dict[str, Any], needle: str
) -> None:
    path = _spec(tmp_path, **changes)
    rc, _, err = main_of(capsys, "sweep", str(path), "--out", str(tmp_path / "o"), "--quiet")
    one_line_error(rc, err, needle)


def test_a_success_criterion_needs_samples(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = {"name": "g", "config": str(SCARA), "grid": {"controller.kp": [300.0]},
            "success": {"metric": "tracking_rms_m", "below": 1.0}}  # fmt: skip
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(spec))
    rc, _, err = main_of(capsys, "sweep", str(path), "--out", str(tmp_path / "o"), "--quiet")
    one_line_error(rc, err, "success: a success criterion needs samples")


def _records(folder: Path) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted((folder / "points").glob("*.json"))]


@pytest.mark.slow
def test_a_small_study_through_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _spec(tmp_path)
    rc, out, err = main_of(capsys, "sweep", str(path), "--out", str(tmp_path / "o"),
                           "--quiet", "--workers", "2")  # fmt: skip
    assert rc == 0, err
    folder = tmp_path / "o" / "mc"
    study = json.loads((folder / "study.json").read_text())
    records = _records(folder)
    assert len(records) == 6
    # the probability, counted again here from the points' own records
    ok = [r["status"] == "completed" and r["tracking_rms_m"] < 1.0e-3 for r in records]
    k = sum(ok)
    assert 0 < k < 6, [r["tracking_rms_m"] for r in records]  # the bound splits the sample
    assert study["success_probability"] == {"all": k / 6}
    ci = stats.binomtest(k, 6).proportion_ci(method="wilson")
    assert study["success_ci95"]["all"] == pytest.approx([ci.low, ci.high], abs=1e-12)
    group = study["groups"]["all"]
    values = sorted(r["tracking_rms_m"] for r in records if r["status"] == "completed")
    assert group["percentiles_completed"]["tracking_rms_m"]["p50"] == pytest.approx(
        float(np.percentile(values, 50)))  # fmt: skip
    worst = group["worst"][0]
    assert worst["tracking_rms_m"] == max(values) and worst["success"] is False
    drawn = {r["point"]["sample"]: r["point"] for r in records}
    assert worst["values"]["controller.kp"] == drawn[worst["sample"]]["controller.kp"]
    # the drawn values are the seeded draw's
    keys = {"uncertainty.payload_mass": ("uniform", (0.0, 3.0)),
            "controller.kp": ("loguniform", (200.0, 800.0))}  # fmt: skip
    expect = SamplePoints(6, 0, "random", keys)
    assert sorted(drawn.values(), key=lambda p: p["sample"]) == list(expect)
    assert f"P(success) = {k / 6:.3f}" in out
    for name in ("success_cdf.png", "success_scatter.png", "table.md", "table.csv"):
        assert (folder / name).stat().st_size > 0


@pytest.mark.slow
def test_an_interrupted_study_resumes_keeping_its_completed_points(tmp_path: Path) -> None:
    # Ctrl-C in the middle of a study of 12 s runs, then a rerun of the same command
    keys = {"uncertainty.payload_mass": {"uniform": [0.0, 2.0]}}
    path = _spec(tmp_path, common={"duration": 12.0},
                 samples={"n": 12, "seed": 1, "method": "sobol", "keys": keys})  # fmt: skip
    points = tmp_path / "o" / "mc" / "points"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    cmd = [sys.executable, "-m", "voltarm.cli", "sweep", str(path), "--out", str(tmp_path / "o"),
           "--quiet", "--workers", "1"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and len(list(points.glob("*.json"))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    before = {p.name: p.read_bytes() for p in points.glob("*.json")}
    assert 2 <= len(before) < 12, len(before)
    assert not (tmp_path / "o" / "mc" / "study.json").exists()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    after = {p.name: p.read_bytes() for p in points.glob("*.json")}
    assert len(after) == 12
    for name, data in before.items():
        assert after[name] == data  # kept, not run again
    study = json.loads((tmp_path / "o" / "mc" / "study.json").read_text())
    assert study["groups"]["all"]["n"] == 12
    # a larger n keeps every point run: the draw is prefix-stable
    path = _spec(tmp_path, common={"duration": 12.0},
                 samples={"n": 14, "seed": 1, "method": "sobol", "keys": keys})  # fmt: skip
    more = subprocess.run([*cmd, "--limit", "0"], env=env, capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    assert more.returncode == 0, more.stderr
    assert "12 runs" in more.stdout  # the 12 of the 14 points that are done


def test_a_changed_variant_runs_again_and_a_variant_is_not_written_into() -> None:
    from voltarm.studies.spec import SweepSpec
    from voltarm.studies.sweep import own_updates, point_updates
    from voltarm.studies.sweep_folder import PointIds

    def spec(jacobian: float) -> SweepSpec:
        return SweepSpec.model_validate({
            "name": "v", "config": SCARA,
            "variants": {"pd": {"controller": {"type": "task_pd", "jacobian_scale": jacobian}}},
            "samples": {"n": 1, "keys": {"controller.kp": {"uniform": [300.0, 400.0]}}},
        })  # fmt: skip

    a, b = spec(0.8), spec(0.9)
    point = {"variant": "pd", "sample": 0, "controller.kp": 350.0}
    ids_a = PointIds(a, SCARA, lambda p: own_updates(a, p))
    ids_b = PointIds(b, SCARA, lambda p: own_updates(b, p))
    assert ids_a(point) != ids_b(point)
    updates = point_updates(a, point)
    assert updates == {"controller": {"type": "task_pd", "jacobian_scale": 0.8},
                       "controller.kp": 350.0}  # fmt: skip
    from voltarm.config import load_config

    loaded = load_config(SCARA, updates=updates)
    assert loaded.controller.kp == 350.0  # type: ignore[attr-defined]
    # the variant's section is copied into the config, not written into
    assert a.variants["pd"]["controller"] == {"type": "task_pd", "jacobian_scale": 0.8}
