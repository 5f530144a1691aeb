"""The baselines on any arm: their rules of ``gains: auto`` against the closed form, their
linearised loops against the simulated closed loop, their check's verdicts against the runs,
and a four-joint redundant arm that every auto-tuned baseline tracks.

Truth comes from outside the code under test: the SCARA's closed-form mass matrix
(``scara_closed_form``) and the motor table written out by hand for the rules, the decay per
tick of the nonlinear compiled run for the linear models, the runs themselves for the verdicts.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import scara_closed_form as cf
from conftest import CONFIGS
from voltarm.analysis import summary
from voltarm.analysis.law_loop import LinearLaw, check_law_at, law_radius, task_feedback
from voltarm.analysis.loop_model import LoopGains, LoopModel, linearise_plant
from voltarm.config import load_config
from voltarm.control.design.bandwidth import FACTORS
from voltarm.control.design.baseline import BaselineGains
from voltarm.errors import SimulationError
from voltarm.experiment import Experiment

SIM1 = CONFIGS / "scara_sim1.yaml"
#: The SCARA's motor table (robots/scara/motors.yaml), by hand.
R, L, KM, JM, RG, VMAX = 1.6, 4.8e-3, 0.26, 2.0e-4, 0.01, 40.0
T = 1e-3
#: Rule 2 by hand: 0.5 rad over half a tick of hold and the armature's L/R = 3 ms.
KD = 0.5 / (T / 2 + L / R)

#: A one-joint turntable (no gravity torque): its task is the tool's y, l sin q.
TURNTABLE = """<robot name="turntable">
  <link name="base"/>
  <joint name="turn" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="3"/></joint>
  <link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="2"/>
    <inertia ixx="0.001" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="arm"/><child link="tool"/>
    <origin xyz="0.4 0 0"/></joint>
  <link name="tool"/>
</robot>
"""

#: A hand-written four-joint arm (a wrist on the three-joint arm of test_any_arm): redundant on
#: a 3-D position task, with gravity on three joints.
ARM4 = """<robot name="handmade4">
  <link name="base"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="300" velocity="2"/></joint>
  <link name="turret"><inertial><origin xyz="0 0 0"/><mass value="4"/>
    <inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="turret"/><child link="upper"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="300" velocity="2"/></joint>
  <link name="upper"><inertial><origin xyz="0.25 0 0"/><mass value="3"/>
    <inertia ixx="0.005" iyy="0.06" izz="0.06" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="2.8" effort="150" velocity="2"/></joint>
  <link name="fore"><inertial><origin xyz="0.2 0 0"/><mass value="2"/>
    <inertia ixx="0.003" iyy="0.03" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="wrist" type="revolute"><parent link="fore"/><child link="hand"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="40" velocity="3"/></joint>
  <link name="hand"><inertial><origin xyz="0.08 0 0"/><mass value="0.8"/>
    <inertia ixx="0.001" iyy="0.003" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="hand"/><child link="tool"/>
    <origin xyz="0.15 0 0"/></joint>
  <link name="tool"/>
</robot>
"""

AUTO: dict[str, dict[str, Any]] = {
    "task_pd": {"type": "task_pd", "gains": "auto", "jacobian_scale": 0.8},
    "computed_voltage": {"type": "computed_voltage", "gains": "auto"},
    "sliding_mode": {"type": "sliding_mode", "gains": "auto", "jacobian_scale": 0.8},
    "joint_pid": {"type": "joint_pid", "gains": "auto"},
}


def _sim1(controller: dict[str, Any], *updates: str) -> Experiment:
    return Experiment.build(load_config(SIM1, [f"controller={controller}", *updates]))


def _chosen(exp: Experiment) -> BaselineGains:
    """What a baseline's ``gains: auto`` chose."""
    assert isinstance(exp.auto, BaselineGains)
    return exp.auto


def _scale(exp: Experiment) -> np.ndarray:
    """The controller's voltage scale as it runs."""
    return np.asarray(exp.controller.voltage_scale)  # type: ignore[attr-defined]


def _sigma_by_hand(q: np.ndarray) -> np.ndarray:
    """``diag(r R / Km) (D(q) + diag(J / r^2))`` with the SCARA's closed-form D."""
    return RG * R / KM * (cf.mass_matrix(q) + np.diag([JM / RG**2] * 3))


@pytest.mark.parametrize("name", list(AUTO))
def test_auto_gains_on_the_scara_are_the_rule_by_hand(name: str) -> None:
    exp = _sim1(AUTO[name])
    q0 = exp.x0[:3]
    p, auto = exp.controller_params, _chosen(exp)
    assert auto.decays and auto.backoffs == 0, auto.rule
    if name != "computed_voltage":  # the computed voltage's model is its voltage scale
        np.testing.assert_allclose(np.array(p.voltage_scale), _sigma_by_hand(q0), rtol=1e-9,
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(_scale(exp), _sigma_by_hand(q0), rtol=1e-9,
                                   atol=1e-12)  # fmt: skip
    if name in ("task_pd", "computed_voltage"):
        assert (p.kd, p.kp) == pytest.approx((KD, KD**2 / 4), rel=1e-12)
        assert p.null_space.gain == 0.0 and p.null_space.damping == 0.0  # square: no null space
    elif name == "sliding_mode":
        # gravity holds the prismatic joint with R r M3 g / Km = 1.21 V; 1.5 times that is
        # below a tenth of v_max, so K = 4 V; phi = K / (kd/2)
        hold = R * RG * cf.M3 * cf.GRAV / KM
        assert 1.5 * hold < 0.1 * VMAX
        assert (p.lam, p.bound, p.boundary) == pytest.approx((KD / 2, 4.0, 4.0 / (KD / 2)))
    else:
        assert (p.kd, p.kp, p.ki) == pytest.approx((KD, KD**2 / 3, KD**3 / 27), rel=1e-12)
    assert auto.spectral_radius < 1.0
    assert auto.as_dict()["controller"] == name


def test_values_the_config_sets_are_kept_and_the_rule_fills_the_rest() -> None:
    pd = _sim1({**AUTO["task_pd"], "kd": 60.0})
    assert (pd.controller_params.kd, pd.controller_params.kp) == (60.0, 900.0)  # kp = kd^2/4
    assert "kd = 60 1/s (from the config)" in _chosen(pd).rule
    pid = _sim1({**AUTO["joint_pid"], "voltage_scale": 2.0, "ki": 5.0})
    np.testing.assert_array_equal(_scale(pid), 2.0 * np.eye(3))
    # a scale of 2 V s^2/rad is 4 to 11 times the SCARA's: the rule backs off, ki stays
    factor = FACTORS[_chosen(pid).backoffs]
    assert factor < 1.0 and _chosen(pid).decays and pid.controller_params.ki == 5.0
    kd = KD * factor
    assert (pid.controller_params.kd, pid.controller_params.kp) == pytest.approx((kd, kd**2 / 3))
    smc = _sim1({**AUTO["sliding_mode"], "bound": 8.0})
    assert smc.controller_params.bound == 8.0
    assert smc.controller_params.boundary == pytest.approx(8.0 / (KD / 2))
    cv = _sim1({**AUTO["computed_voltage"], "kp": 1000.0})
    assert (cv.controller_params.kp, cv.controller_params.kd) == (1000.0, pytest.approx(KD))


def test_manual_baselines_keep_their_law_and_model_resolves_at_the_start() -> None:
    manual = _sim1({"type": "task_pd", "jacobian_scale": 0.8})
    assert manual.auto is None and manual.controller_params.kd == 108.0
    np.testing.assert_array_equal(_scale(manual), np.eye(3))
    scaled = _sim1({"type": "joint_pid", "voltage_scale": "model"})
    np.testing.assert_allclose(_scale(scaled), _sigma_by_hand(scaled.x0[:3]),
                               rtol=1e-9, atol=1e-12)  # fmt: skip


def test_task_pds_law_loop_is_the_papers_loop_with_the_estimator_frozen() -> None:
    exp = _sim1(AUTO["task_pd"])
    q0 = exp.x0[:3]
    _, _, Ad, Bd = linearise_plant(exp.robot, exp.motors, q0, T)
    Jt = np.array(exp.task.kinematics(q0)[2])
    for delay in (0, 2):
        gains = LoopGains(5102.0, 142.9, 0.0, 0.8, _sigma_by_hand(q0), delay=delay)
        paper = LoopModel(Ad, Bd, Jt, T, gains, 0.0).radius()
        assert law_radius(Ad, Bd, task_feedback(Jt, gains), delay) == pytest.approx(paper, 1e-12)


def _turntable(tmp: Path, controller: dict[str, Any], q0: float, ticks: int) -> Experiment:
    (tmp / "turntable.urdf").write_text(TURNTABLE)
    config = {
        "name": "turntable", "task": {"type": "position", "axes": "y"},
        "robot": {"urdf": "turntable.urdf", "end_effector": "tool", "initial": {"q": [q0]}},
        "controller": controller,
        # the path rests at q = 0 for the whole run (its move starts at t = 100 s)
        "trajectory": {"type": "line", "start": [0.4, 0.0, 0.2], "end": [0.4, 0.01, 0.2],
                       "duration": 1.0, "start_time": 100.0},
        "duration": ticks * T, "sampling_period": T, "monitor": {"check_path": False},
    }  # fmt: skip
    (tmp / "turntable.yaml").write_text(yaml.safe_dump(config))
    return Experiment.build(load_config(tmp / "turntable.yaml"))


DECAY_CASES = [  # controller, q0 [rad], the two windows' starts, the window's length [ticks]
    ("task PD", {"type": "task_pd"}, 0.01, 200, 600, 50),
    ("sliding mode in its layer", {"type": "sliding_mode", "gains": "auto"}, 0.01, 200, 600, 50),
    ("computed voltage", {"type": "computed_voltage"}, 0.01, 200, 600, 50),
    ("joint PID", {"type": "joint_pid"}, 0.01, 200, 600, 50),
    ("computed voltage, unstable", {"type": "computed_voltage", "kp": 1e6, "kd": 2000.0},
     1e-9, 10, 40, 5),
    ("joint PID, unstable", {"type": "joint_pid", "kp": 2e4, "kd": 200.0, "ki": 0.0},
     1e-9, 30, 130, 20),
]  # fmt: skip


@pytest.mark.parametrize(
    ("controller", "q0", "a", "b", "width"), [c[1:] for c in DECAY_CASES],
    ids=[c[0] for c in DECAY_CASES],
)  # fmt: skip
def test_each_baselines_linear_loop_decays_or_grows_as_its_run_does(
    tmp_path: Path, controller: dict[str, Any], q0: float, a: int, b: int, width: int
) -> None:
    exp = _turntable(tmp_path, controller, q0, b + width + 5)
    model = exp.controller.loop_law(0)  # type: ignore[attr-defined]
    rho = check_law_at(exp.robot, exp.motors, exp.task, T, np.zeros(1), model).rho_frozen
    try:
        q = exp.run()["q"][:, 0]
    except SimulationError as exc:  # pragma: no cover - the windows end before any limit
        raise AssertionError(str(exc)) from exc
    # the envelope of the joint's deviation from the rest point, per tick
    measured = (np.abs(q[b : b + width]).max() / np.abs(q[a : a + width]).max()) ** (1 / (b - a))
    assert measured == pytest.approx(rho, abs=2e-3), (rho, measured)
    assert (rho > 1.0) == (measured > 1.0)


CHECK_CASES = [  # on Simulation 1 for 3 s, with the run's status
    ("task PD auto", AUTO["task_pd"], "stable", "completed"),
    ("joint PID auto", AUTO["joint_pid"], "stable", "completed"),
    ("computed voltage auto", AUTO["computed_voltage"], "stable", "completed"),
    ("task PD, model scale, kd 2000", {"type": "task_pd", "voltage_scale": "model",
                                       "kd": 2000.0, "kp": 1e6}, "unstable", "diverged"),
    ("joint PID, model scale, kd 1500", {"type": "joint_pid", "voltage_scale": "model",
                                         "kd": 1500.0, "kp": 5e5}, "unstable", "diverged"),
    ("sliding mode, manual layer", {"type": "sliding_mode", "jacobian_scale": 0.8},
     "at risk", "completed"),
]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    ("controller", "verdict", "status"), [c[1:] for c in CHECK_CASES],
    ids=[c[0] for c in CHECK_CASES],
)  # fmt: skip
def test_the_checks_verdict_for_a_baseline_is_what_its_run_does(
    controller: dict[str, Any], verdict: str, status: str
) -> None:
    exp = _sim1(controller, "duration=3.0")
    report = exp.check()
    assert report is not None and not report.estimator
    assert report.verdict == verdict, report.reason
    try:
        result = exp.run()
    except SimulationError as exc:
        result = exc.result
    metrics = summary(result)
    assert metrics["status"] == status, metrics.get("reason")


@pytest.fixture(scope="module")
def arm4(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("arm4")
    (folder / "arm4.urdf").write_text(ARM4)
    config = {
        "name": "arm4", "task": {"type": "position"},
        "robot": {"urdf": "arm4.urdf", "end_effector": "tool",
                  "initial": {"q": [0.3, -0.5, 1.2, 0.4]}},
        "controller": {"type": "fuzzy_task_space", "gains": "auto", "jacobian_scale": 0.8},
        "trajectory": {"type": "circle", "relative": True, "center": [0, 0, 0], "radius": 0.05,
                       "period": 4.0, "plane": "xy", "phase_deg": 180},
        "duration": 4.0, "sampling_period": T,
    }  # fmt: skip
    (folder / "arm4.yaml").write_text(yaml.safe_dump(config))
    return folder / "arm4.yaml"


#: The largest task error of the second half each auto baseline may leave on the four-joint arm
#: (nominal plant): task PD and the sliding mode keep gravity's steady error (2.1 mm measured),
#: the computed voltage cancels its exact model, the joint PID integrates gravity away.
ARM4_BOUNDS = {"task_pd": 3e-3, "sliding_mode": 3e-3, "computed_voltage": 1e-4, "joint_pid": 1e-4}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(AUTO))
def test_every_auto_baseline_tracks_a_four_joint_redundant_arm(name: str, arm4: Path) -> None:
    exp = Experiment.build(load_config(arm4, [f"controller={AUTO[name]}"]))
    params = exp.controller_params
    if name != "joint_pid":  # the task-space ones hold the null space as the paper's does
        assert params.null_space.gain > 0.0 and params.null_space.damping > 0.0
    report = exp.check()
    assert report is not None
    assert report.verdict == "stable", report.reason
    metrics = summary(exp.run())
    assert metrics["status"] == "completed", metrics.get("reason")
    assert metrics["tracking_max_last_half_m"] < ARM4_BOUNDS[name]
    assert metrics["voltage_ratio_max_after_100ms"] < 0.5


def test_a_null_space_gain_the_config_sets_is_kept_on_a_redundant_arm(arm4: Path) -> None:
    controller = {**AUTO["task_pd"], "null_space": {"gain": 100.0, "damping": 5.0}}
    exp = Experiment.build(load_config(arm4, [f"controller={controller}"]))
    assert exp.controller_params.null_space.gain == 100.0
    assert exp.controller_params.null_space.damping == 5.0
    assert "null_space.gain = 100 1/s^2 (from the config)" in _chosen(exp).rule
    auto = Experiment.build(load_config(arm4, [f"controller={AUTO['task_pd']}"]))
    assert auto.controller_params.null_space.gain == pytest.approx((KD / 5) ** 2)


def test_a_static_law_has_no_memory() -> None:
    law = LinearLaw.static(np.array([[-1.0, -2.0]]))
    assert law.Ac.shape == (0, 0) and law.Cc.shape == (1, 0)
    np.testing.assert_array_equal(law.static_gain, law.Cx)
