"""The record's tracking error is the tool's, not the sensor's: ``X, e, ed, edd`` of the plant's
true state, the controller's view kept as ``*_measured``, and the metrics of each.

Truth: the SCARA's closed-form forward kinematics and Jacobian (tests/scara_closed_form.py) of
the recorded ``q, qd``; for the 6-D pose task, Pinocchio's frame placement and ``log3``; for a pure
delay, the measurement is the truth of d ticks before.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import scara_closed_form as cf
from conftest import CONFIGS
from voltarm.analysis import summary
from voltarm.analysis.metrics import error_norm
from voltarm.config import load_config
from voltarm.experiment import Experiment
from voltarm.sim import SimResult

SIM1 = CONFIGS / "scara_sim1.yaml"


def _run(config: Path, overrides: list[str]) -> tuple[Experiment, SimResult]:
    exp = Experiment.build(load_config(config, overrides))
    return exp, exp.run()


@pytest.mark.parametrize("compiled", [True, False])
def test_a_delayed_sensor_records_the_true_and_the_measured_tool(compiled: bool) -> None:
    overrides = ["duration=2", "uncertainty.sensor.delay_ticks=2", "controller.kd=60",
                 "controller.kp=900", "controller.alpha=0.05"]  # fmt: skip
    if not compiled:
        overrides.append("integration.backend=pinocchio")
    _, result = _run(SIM1, overrides)
    assert result.meta["loop"] == ("compiled" if compiled else "python")
    q, qd = result["q"], result["qd"]
    X_true = np.array([cf.position(row) for row in q])
    np.testing.assert_allclose(result["X"], X_true, atol=1e-12)
    np.testing.assert_allclose(result["e"], result["X_d"] - X_true, atol=1e-12)
    V_true = np.array([cf.jacobian(a) @ b for a, b in zip(q, qd, strict=True)])
    np.testing.assert_allclose(result["ed"], result["V_d"] - V_true, atol=1e-10)
    A_true = np.vstack([np.zeros(3), np.diff(V_true, axis=0) / 1e-3])
    np.testing.assert_allclose(result["edd"], result["A_d"] - A_true, atol=1e-6)
    # the controller saw the state of two ticks before (the first one until there was one)
    np.testing.assert_allclose(result["X_measured"][2:], X_true[:-2], atol=1e-12)
    np.testing.assert_allclose(result["X_measured"][:2], X_true[[0, 0]], atol=1e-12)
    assert np.max(np.abs(result["X_measured"] - result["X"])) > 1e-5  # they differ
    metrics = summary(result)
    half = len(result) // 2
    true_rms = float(np.sqrt(np.mean(np.sum((result["X_d"] - X_true) ** 2, axis=1)[half:])))
    assert metrics["tracking_rms_last_half_m"] == pytest.approx(true_rms, rel=1e-9)
    measured = np.linalg.norm(result["X_d"] - result["X_measured"], axis=1)[half:]
    assert metrics["measured_tracking_rms_last_half_m"] == pytest.approx(
        float(np.sqrt(np.mean(measured**2))), rel=1e-9
    )
    assert metrics["measured_tracking_rms_last_half_m"] != metrics["tracking_rms_last_half_m"]


def test_without_a_sensor_there_is_one_view() -> None:
    _, result = _run(SIM1, ["duration=0.5"])
    assert not any(name.endswith("_measured") for name in result.signals)
    assert "measured_tracking_rms_last_half_m" not in summary(result)
    X_true = np.array([cf.position(row) for row in result["q"]])
    np.testing.assert_allclose(result["X"], X_true, atol=1e-12)


def test_noise_is_in_the_measured_tool_only() -> None:
    # white noise of std sigma on q moves the measured tool by J w: E|X_m - X|^2 is
    # sigma^2 trace(J J^T), averaged over the run; the true X has none of it
    sigma = 2e-5
    overrides = ["duration=2", f"uncertainty.sensor.noise_q={sigma}", "controller.alpha=0.02"]
    _, result = _run(SIM1, overrides)
    X_true = np.array([cf.position(row) for row in result["q"]])
    np.testing.assert_allclose(result["X"], X_true, atol=1e-12)
    np.testing.assert_allclose(error_norm(result), np.linalg.norm(result["X_d"] - X_true, axis=1),
                               atol=1e-12)  # fmt: skip
    gap = np.sum((result["X_measured"] - X_true) ** 2, axis=1)
    predicted = sigma**2 * np.mean([np.trace(cf.jacobian(q) @ cf.jacobian(q).T)
                                    for q in result["q"]])  # fmt: skip
    assert np.mean(gap) == pytest.approx(predicted, rel=0.1)
    assert error_norm(result, measured=True).shape == error_norm(result).shape


def test_the_pose_tasks_true_orientation_error_is_the_log_of_the_plants_rotation() -> None:
    overrides = ["duration=0.3", "uncertainty.sensor.delay_ticks=1"]
    exp, result = _run(CONFIGS / "ur5_pose.yaml", overrides)
    model = exp.robot.model
    data = model.createData()
    for k in (0, 50, 150, len(result) - 1):
        pin.framesForwardKinematics(model, data, result["q"][k])
        placement = data.oMf[exp.robot.frame_id]
        e = result["e"][k]
        np.testing.assert_allclose(e[:3], result["X_d"][k] - placement.translation, atol=1e-12)
        log = pin.log3(exp.task.R_desired @ placement.rotation.T)
        np.testing.assert_allclose(e[3:], log, atol=1e-10)


def test_a_run_stopped_at_its_first_tick_reports_no_tracking_error() -> None:
    from voltarm.errors import SimulationError
    from voltarm.plants import ElectricArm
    from voltarm.uncertainty import perturbed_motors

    exp = Experiment.build(load_config(SIM1, ["duration=1"]))
    exp.arm = ElectricArm(exp.robot, perturbed_motors(exp.motors, {"L": 1e-6}))  # blows up
    with pytest.raises(SimulationError) as info:
        exp.run()
    result = info.value.result
    assert result is not None and len(result) == 1
    metrics = summary(result)
    assert metrics["status"] == "failed"
    assert metrics["steps"] == 1 and metrics["ticks_planned"] == 1000
    for key in ("tracking_rms_m", "tracking_rms_last_half_m", "tracking_max_last_half_m"):
        assert metrics[key] is None, key  # undefined, not 0 mm
