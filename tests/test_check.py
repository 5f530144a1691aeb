"""The check before the run against the run itself: the sensor's delay, the estimator's premise
sets, a start off the path, wind-up, and what the check says it does not model.

Truth is the full nonlinear simulation of each configuration (the plant with its own
uncertainty, the sensor, the amplifier): a verdict of ``stable`` or ``marginal`` (exit 0 without
a warning) must be followed by a completed run, and ``unstable`` by a run that fails or
diverges.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from conftest import CONFIGS
from voltarm.analysis import summary
from voltarm.analysis.loop_model import LoopGains, LoopModel, linearise_plant
from voltarm.config import load_config
from voltarm.errors import SimulationError
from voltarm.experiment import Experiment
from voltarm.robot import Task

SIM1 = CONFIGS / "scara_sim1.yaml"
OK = ("stable", "marginal")
#: The UR5 as a new user writes it: the robot line, a relative circle, gains: auto.
UR5_AUTO = {
    "name": "ur5_auto", "robot": {"name": "ur5"}, "task": {"type": "position"},
    "controller": {"type": "fuzzy_task_space", "gains": "auto", "jacobian_scale": 0.8},
    "trajectory": {"type": "circle", "relative": True, "center": [0, 0, 0], "radius": 0.1,
                   "period": 6.0, "plane": "xy", "phase_deg": 180.0},
    "duration": 3.0, "sampling_period": 0.001,
}  # fmt: skip


@pytest.fixture(scope="module")
def ur5_auto(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ur5") / "ur5_auto.yaml"
    path.write_text(yaml.safe_dump(UR5_AUTO))
    return path


def _checked_run(config: Any, overrides: list[str]) -> tuple[str, str, Any, Any]:
    """The check's verdict, the run's status, the report and the record."""
    exp = Experiment.build(load_config(config, overrides))
    report = exp.check()
    assert report is not None
    try:
        result = exp.run()
    except SimulationError as exc:
        assert exc.result is not None
        result = exc.result
    return report.verdict, summary(result)["status"], report, result


def _verdict_and_status(config: Any, overrides: list[str]) -> tuple[str, str, Any]:
    verdict, status, report, _ = _checked_run(config, overrides)
    return verdict, status, report


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0, 1, 2, 3])
@pytest.mark.parametrize("arm", ["scara, the paper's gains", "ur5, gains: auto"])
def test_the_check_sees_the_sensors_delay(arm: str, delay: int, ur5_auto: Path) -> None:
    config = SIM1 if arm.startswith("scara") else ur5_auto
    overrides = ["duration=3", f"uncertainty.sensor.delay_ticks={delay}"]
    verdict, status, report = _verdict_and_status(config, overrides)
    if verdict in OK:
        assert status == "completed", report.reason
    if verdict == "unstable":
        assert status in ("failed", "diverged"), report.reason
    if arm.startswith("scara"):
        # the paper's kd = 108 leaves no room for a tick of delay: the frozen loop grows
        assert (verdict == "stable") == (delay == 0), report.reason
        if delay:
            assert "(the sensor's delay of" in report.reason
    else:
        # gains: auto puts the delay into kd and alpha (rules 2 and 4) and tracks with it
        assert verdict in OK and status == "completed", report.reason
        rule = report.figures["phase_lag_rad"]
        assert rule["sensor_delay"] == pytest.approx(rule["total"] - rule["hold"]
                                                     - rule["armature"])  # fmt: skip
    phase = [n for n in report.notes if n.startswith("phase at the crossover")]
    assert phase and ((f"{delay}-tick delay" in phase[0]) == (delay > 0))


def test_the_delay_is_z_to_the_minus_d_in_the_linear_loop() -> None:
    # The linear loop with the estimator frozen, against the recurrence written out by hand:
    # x+ = Ad x + Bd v,  v = -Jh^-1 J (kp dq + kd dqd) of the state d ticks before
    # (the paper's law, Sigma = I, on the SCARA's square task).
    exp = Experiment.build(load_config(SIM1, ["duration=1"]))
    q0 = exp.x0[:3]
    _, _, Ad, Bd = linearise_plant(exp.robot, exp.motors, q0, 1e-3)
    _, _, Jt = Task(exp.robot).kinematics(q0)
    Jt = np.array(Jt)
    gain = np.linalg.inv(0.8 * Jt) @ Jt  # Jh^-1 J = 1.25 I
    kp, kd = 388.0, 108.0
    rng = np.random.default_rng(0)
    for delay in (0, 1, 3):
        model = LoopModel(Ad, Bd, Jt, 1e-3, LoopGains.of(exp.controller, delay=delay), 0.0)
        M = model.matrix()
        history = [rng.normal(size=9) * 1e-3 for _ in range(delay + 1)]  # oldest first
        z = np.concatenate([history[-1], *[h[:6] for h in history[-2::-1]], Jt @ history[0][3:6]])
        assert z.shape == (M.shape[0],)
        for _ in range(40):
            old = history[-1 - delay]
            v = -gain @ (kp * old[:3] + kd * old[3:6])
            history.append(Ad @ history[-1] + Bd @ v)
            z = M @ z
            np.testing.assert_allclose(z[:9], history[-1], rtol=1e-9, atol=1e-15)
        # and the growth the recurrence shows is the matrix's spectral radius
        assert (model.radius() > 1.0) == (delay > 0)


def test_narrow_sets_are_seen_through_the_learned_premise() -> None:
    narrow = ["duration=3", "controller.membership={e: 0.02, ed: 0.1, edd: 1.0}"]
    verdict, status, report = _verdict_and_status(SIM1, narrow)
    assert verdict == "unstable" and status in ("diverged", "failed")
    paper, _, paper_report = _verdict_and_status(SIM1, ["duration=3"])
    assert paper == "stable"
    # the linearised loops with equal consequents are the same; only the learned premise differs
    assert report.rho_frozen == pytest.approx(paper_report.rho_frozen, rel=1e-12)
    assert paper_report.figures["premise_margin"] > 2.0 > report.figures["premise_margin"]


def test_a_start_that_saturates_is_at_risk_with_its_voltage() -> None:
    exp = Experiment.build(load_config(SIM1, ["duration=1"]))
    x0 = exp.trajectory(0.0)[0] + np.array([0.02, 0.0, 0.0])
    q0 = Task(exp.robot).inverse_kinematics(x0, exp.x0[:3])
    verdict, _, report = _verdict_and_status(
        SIM1, ["duration=3", f"robot.initial={{q: {q0.tolist()}}}"]
    )
    start = [f for f in report.findings if f.topic == "start"]
    assert start and start[0].level == "at risk"
    assert "the first tick commands" in start[0].text and "v_max = 40 V" in start[0].text
    assert verdict in ("at risk", "unstable")


def test_wind_up_off_and_on_from_a_start_off_the_path() -> None:
    exp = Experiment.build(load_config(SIM1, ["duration=1"]))
    x0 = exp.trajectory(0.0)[0] + np.array([0.05, 0.0, 0.0])
    q0 = Task(exp.robot).inverse_kinematics(x0, exp.x0[:3])
    out = {}
    for on in (False, True):
        overrides = ["duration=3", f"robot.initial={{q: {q0.tolist()}}}",
                     f"controller.anti_windup={str(on).lower()}"]  # fmt: skip
        verdict, status, _, result = _checked_run(SIM1, overrides)
        out[on] = (verdict, status, result)
    wound = float(np.max(np.abs(out[False][2]["ybar"])))
    bounded = float(np.max(np.abs(out[True][2]["ybar"])))
    assert wound > 10 * 40.0  # the consequents wind up far beyond the 40 V amplifier
    assert bounded <= 40.0 + 1e-9  # the projection keeps them within it
    late = out[True][2].t > 0.1
    assert np.max(np.abs(out[True][2]["v_cmd"][late])) < 0.1 * np.max(
        np.abs(out[False][2]["v_cmd"][late])
    )
    for on in (False, True):  # neither tracks with the paper's narrow sets: both are foreseen
        assert out[on][0] == "unstable" and out[on][1] in ("diverged", "failed")


def test_every_report_ends_with_what_it_does_not_model() -> None:
    overrides = ["duration=1", "uncertainty.payload_mass=1.0",
                 "uncertainty.sensor.quantization=1e-4",
                 "uncertainty.coulomb_friction=0.5"]  # fmt: skip
    exp = Experiment.build(load_config(SIM1, overrides))
    report = exp.check()
    assert report is not None
    line = report.not_modelled_line()
    assert line.startswith("not modelled: ")
    assert "a payload of 1 kg" in line and "Coulomb friction" in line
    assert "quantisation as the deterministic error it is" in line
    assert report.as_dict()["not_modelled"] == list(report.not_modelled)


def test_the_null_space_check_sees_a_posture_that_drifts_to_a_limit() -> None:
    # the Panda with a posture too soft to hold its self-motion against gravity: the ideal
    # closed loop leaves joint 6's limits, and so does the run
    overrides = ["duration=3", "controller.null_space={gain: 10.0, damping: 6.0}"]
    verdict, status, report, result = _checked_run(CONFIGS / "panda_circle.yaml", overrides)
    posture = [f for f in report.findings if f.topic == "posture"]
    assert posture and posture[0].level == "unstable", report.findings
    assert "joint 'panda_joint6'" in posture[0].text
    assert report.figures["null_space_limit_margin"] < 0.0
    assert verdict == "unstable" and status == "failed"
    assert "joint 'panda_joint6' left its limits" in result.meta["error"]
    # and with the rule's own posture the same arm stays inside them, as the check says
    stiff, stiff_status, stiff_report = _verdict_and_status(CONFIGS / "panda_circle.yaml",
                                                            ["duration=3"])  # fmt: skip
    assert stiff_report.figures["null_space_limit_margin"] > 0.02
    assert stiff_status == "completed" and stiff in (*OK, "at risk")
