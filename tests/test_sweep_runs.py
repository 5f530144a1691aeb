"""Sweeps from the command line: resume only the same experiment, retry failed and corrupt
points, count diverged points, refuse bad specs, an unreachable scheduler and an ``--out`` that is
a file in one line."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
import yaml

from cli_helpers import (
    SCARA,
    main_of,
    one_line_error,
)
from conftest import CONFIGS


def _sweep_spec(tmp_path: Path, common: dict, grid: dict | None = None) -> Path:
    spec = {"name": "sw", "config": str(SCARA), "common": common,
            "grid": grid or {"controller.alpha": [0.0, 0.285]}}  # fmt: skip
    path = tmp_path / "sw.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


@pytest.mark.slow
def test_sweep_resume_refuses_a_changed_experiment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from voltarm.study import point_id, sweep, sweep_identity

    path = _sweep_spec(tmp_path, {"duration": 0.1})
    sweep(path, tmp_path / "out", workers=1, progress=False)
    spec_before = (tmp_path / "out" / "sw" / "spec.yaml").read_bytes()
    path = _sweep_spec(tmp_path, {"duration": 0.05})
    rc, _, err = main_of(capsys, "sweep", str(path), "--out", str(tmp_path / "out"), "--quiet")
    one_line_error(rc, err, "holds a sweep of another experiment")
    assert (tmp_path / "out" / "sw" / "spec.yaml").read_bytes() == spec_before
    table = (tmp_path / "out" / "sw" / "table.csv").read_text()
    assert ",100," in table and ",50," not in table  # no mix of old and new points
    # the id covers the common part and the config's content
    from voltarm.study import SweepSpec

    a = SweepSpec(name="a", config=SCARA, common={"duration": 1.0})
    b = SweepSpec(name="a", config=SCARA, common={"duration": 2.0})
    p = {"controller.alpha": 0.0}
    assert point_id(p, sweep_identity(a, SCARA)) != point_id(p, sweep_identity(b, SCARA))


@pytest.mark.slow
def test_retry_failed_and_corrupt_points(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from voltarm.study import sweep

    path = _sweep_spec(tmp_path, {"duration": 0.05},
                       {"controller.alpha": [0.0], "controller.kd": [108.0, -1.0]})  # fmt: skip
    study = sweep(path, tmp_path / "out", workers=1, progress=False)
    points = tmp_path / "out" / "sw" / "points"
    failed = [f for f in points.glob("*.json") if json.loads(f.read_text())["status"] == "failed"]
    good = [f for f in points.glob("*.json") if f not in failed]
    assert len(study.rows) == 2 and len(failed) == 1
    stamp = json.loads(failed[0].read_text())["started"]
    good[0].write_text('{"status": "compl')  # corrupt
    warnings: list[str] = []
    study = sweep(path, tmp_path / "out", workers=1, progress=False, retry_failed=True,
                  warn=warnings.append)  # fmt: skip
    assert any(good[0].name in w and "corrupt" in w for w in warnings), warnings
    assert json.loads(good[0].read_text())["status"] == "completed"  # rerun
    assert json.loads(failed[0].read_text())["started"] != stamp  # retried
    assert len(study.rows) == 2


@pytest.mark.slow
def test_sweep_counts_diverged_points(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = {"name": "ur", "config": str(CONFIGS / "ur5_circle.yaml"),
            "common": {"duration": 1.0, "monitor.stability_check": "off",
                       # the paper's law and gains by hand, as ur5_circle had before gains: auto
                       "controller.gains": "manual", "controller.kp": 388.0,
                       "controller.kd": 108.0, "controller.null_space.gain": 20.0},
            "grid": {"controller.alpha": [0.05, 0.285]}}  # fmt: skip
    path = tmp_path / "ur.yaml"
    path.write_text(yaml.safe_dump(spec))
    rc, out, err = main_of(capsys, "sweep", str(path), "--out", str(tmp_path), "--quiet",
                         "--workers", "1")  # fmt: skip
    assert rc == 0, err
    assert "2 runs: 1 completed, 1 diverged, 0 failed" in out
    table = (tmp_path / "ur" / "table.md").read_text()
    assert "**diverged**" in table and "saturation" in table
    csv_text = (tmp_path / "ur" / "table.csv").read_text()
    assert ",reason," in csv_text.splitlines()[0]
    assert csv_text.rstrip().endswith("# 1 completed, 1 diverged, 0 failed")
    assert (tmp_path / "ur" / "figures" / "tracking_rms_last_half_m.png").is_file()


@pytest.mark.slow
def test_scheduler_garbage_and_unreachable(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _sweep_spec(tmp_path, {"duration": 0.05})
    for address in ("garbage", "tcp://127.0.0.1:9"):
        start = time.monotonic()
        rc, _, err = main_of(capsys, "sweep", str(path), "--out", str(tmp_path / "o"),
                           "--scheduler", address, "--quiet")  # fmt: skip
        one_line_error(rc, err, "cannot reach a Dask scheduler")
        assert time.monotonic() - start < 20


@pytest.mark.parametrize(
    "kind, spec, needle",
    [
        ("sweep", {"grid": {"controller.alpha": []}}, "no values"),
        ("sweep", {"grid": {}}, "grid or a random sample"),
        ("sweep", {"random": {"samples": 2, "ranges": {"controller.alpha": [0.5, 0.0]}}},
         "reversed"),
        ("sweep", {"grid": {"controller.alpha": [0.1, 0.1]}}, "more than once"),
        ("compare", {"variants": {}}, "at least one variant"),
    ],
)  # fmt: skip
def test_bad_study_specs(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    kind: str,
    spec: dict[str, object],
    needle: str,
) -> None:
    base = {"name": "s", "config": str(SCARA)} if kind == "sweep" else {
        "name": "s", "scenarios": {"a": {"config": str(SCARA)}}}  # fmt: skip
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({**base, **spec}))
    rc, _, err = main_of(capsys, kind, str(path), "--out", str(tmp_path / "o"), *(
        ["--quiet"] if kind == "sweep" else []))  # fmt: skip
    one_line_error(rc, err, needle)


def test_sweep_out_that_is_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _sweep_spec(tmp_path, {"duration": 0.05})
    (tmp_path / "f").write_text("")
    rc, _, err = main_of(capsys, "sweep", str(path), "--out", str(tmp_path / "f"), "--quiet")
    one_line_error(rc, err, "is a file")
