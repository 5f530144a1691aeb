"""Gains from the model: the generalised law (voltage scale), ``gains: auto`` on many arms, the
linearised check against simulation, and honest run statuses.

Truth comes from outside the code under test: the plant's own derivative for the voltage scale,
the closed-form motor circuit for the linearised plant, a hand-written evaluation of the law for
one tick, and full nonlinear simulations for the check's verdicts.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.signal
import yaml

from conftest import CONFIGS
from reference_laws import FuzzyReference
from test_any_arm import ARM_URDF
from voltarm.analysis import summary
from voltarm.analysis.stability import linearise_plant
from voltarm.cli import main
from voltarm.config import load_config
from voltarm.control import FuzzyTaskSpaceController
from voltarm.control.design import AutoGains, model_voltage_scale
from voltarm.errors import SimulationError
from voltarm.experiment import Experiment
from voltarm.plants import ElectricArm
from voltarm.robot.reach import _first_joint_height

SIM1 = str(CONFIGS / "scara_sim1.yaml")
UR5 = str(CONFIGS / "ur5_circle.yaml")
PAPER_GAINS_ON_UR3 = {
    "robot.name": "ur3", "controller.gains": "manual", "controller.kp": 388.0,
    "controller.kd": 108.0, "controller.alpha": 0.285,
}  # fmt: skip

LIFT_URDF = """<robot name="lift4">
  <link name="base"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="column"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="200" velocity="2"/></joint>
  <link name="column"><inertial><origin xyz="0 0 0.2"/><mass value="6"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="lift" type="prismatic"><parent link="column"/><child link="carriage"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="0.5" effort="400" velocity="0.5"/></joint>
  <link name="carriage"><inertial><origin xyz="0 0 0"/><mass value="4"/>
    <inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="carriage"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="150" velocity="2"/></joint>
  <link name="upper"><inertial><origin xyz="0.2 0 0"/><mass value="3"/>
    <inertia ixx="0.004" iyy="0.04" izz="0.04" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="2"/></joint>
  <link name="fore"><inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
    <inertia ixx="0.002" iyy="0.012" izz="0.012" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="fore"/><child link="tool"/>
    <origin xyz="0.3 0 0"/></joint>
  <link name="tool"/>
</robot>
"""

MOTOR = {"R": 1.6, "L": 4.8e-3, "Kb": 0.26, "Km": 0.26, "J": 2e-4, "B": 1e-3, "v_max": 40.0}

#: A new arm as a new user writes it: the robot line, a relative circle, ``gains: auto``.
ANY_ARM: dict[str, Any] = {
    "name": "any_arm",
    "robot": {"name": "ur5"},
    "task": {"type": "position"},
    "controller": {"type": "fuzzy_task_space", "gains": "auto", "jacobian_scale": 0.8},
    "trajectory": {
        "type": "circle",
        "relative": True,
        "center": [0, 0, 0],
        "radius": 0.1,
        "period": 6.0,
        "plane": "xy",
        "phase_deg": 180.0,
    },
    "duration": 12.0,
    "sampling_period": 0.001,
}


def _build(config: str | Path, updates: dict[str, Any]) -> Experiment:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return Experiment.build(load_config(config, updates=updates))


def _run(exp: Experiment) -> dict[str, Any]:
    try:
        result = exp.run()
    except SimulationError as exc:
        assert exc.result is not None
        result = exc.result
    return summary(result)


def _strict_json(path: Path) -> Any:
    def refuse(name: str) -> None:
        raise ValueError(f"{path}: {name} is not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


@pytest.fixture(scope="module")
def arm_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("arms")
    (folder / "arm3.urdf").write_text(ARM_URDF)
    (folder / "lift4.urdf").write_text(LIFT_URDF)
    config = folder / "any_arm.yaml"
    config.write_text(yaml.safe_dump(ANY_ARM))
    return {"arm3": folder / "arm3.urdf", "lift4": folder / "lift4.urdf", "config": config}


# --- the generalised law ---------------------------------------------------------------------


def test_model_voltage_scale_inverts_the_plant_at_rest() -> None:
    """Sigma v-to-acceleration: with the current in steady state (I = v / R at rest) the plant's
    own derivative (Pinocchio's ABA with the rotor inertia) accelerates by Sigma^-1 v."""
    exp = _build(UR5, {"duration": 1.0})
    robot, motors = exp.robot, exp.motors
    q = exp.x0[: robot.nq]
    arm = ElectricArm(robot, motors, backend="pinocchio")
    sigma = model_voltage_scale(robot, motors, q)
    rng = np.random.default_rng(3)
    n = robot.nv
    zero = np.zeros(n)
    base = arm.derivative(np.concatenate([q, zero, zero]), zero, zero)[n : 2 * n]
    for _ in range(3):
        v = rng.uniform(-5, 5, n)
        qdd = arm.derivative(np.concatenate([q, zero, v / motors.R]), v, zero)[n : 2 * n]
        np.testing.assert_allclose(sigma @ (qdd - base), v, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("compiled", [True, False])
def test_one_tick_of_the_scaled_law_by_hand(compiled: bool) -> None:
    """Tick 0 (f = 0, A_0 = 0): v = Sigma Jh^-1 (A_d + kd ed + kp e), s = Sigma Jh^-1 (edd + kd
    ed + kp e), evaluated here with numpy from the robot's own kinematics."""
    scale = [[0.7, 0.1, 0.0], [0.1, 0.5, 0.0], [0.0, 0.0, 0.3]]
    exp = _build(SIM1, {"controller.voltage_scale": scale, "duration": 0.01})
    ctrl = exp.controller
    assert isinstance(ctrl, FuzzyTaskSpaceController)
    if not compiled:
        ctrl._tree = None  # the kinematics from Pinocchio, the same compiled law
    q = exp.x0[:3] + np.array([0.01, -0.02, 0.003])
    qd = np.array([0.1, -0.2, 0.05])
    x_d, v_d, a_d = np.array([0.66, 0.64, 0.01]), np.array([0.02, -0.01, 0.0]), np.ones(3)
    v = ctrl.step(0.0, q, qd, x_d, v_d, a_d)
    X = exp.robot.task_position(q)
    J = exp.robot.task_jacobian(q)
    e, ed, edd = x_d - X, v_d - J @ qd, a_d - 0.0
    p = ctrl.params
    Jh = p.jacobian_scale * J
    expect_v = np.array(scale) @ np.linalg.solve(Jh, a_d + p.kd * ed + p.kp * e)
    expect_s = np.array(scale) @ np.linalg.solve(Jh, edd + p.kd * ed + p.kp * e)
    np.testing.assert_allclose(v, expect_v, rtol=1e-10)
    np.testing.assert_allclose(ctrl.telemetry["s"], expect_s, rtol=1e-10)


def _papers_law(record: Any, T: float) -> np.ndarray:
    """The paper's law (16) with its estimator (22-24, 29) written out here from the paper,
    on the SCARA's closed-form kinematics, tick by tick on the recorded measurements."""
    import scara_closed_form as cf

    kp, kd, alpha, scale = 388.0, 108.0, 0.285, 0.8
    centers = np.array([0.1, 0.5, 5.0])  # e, ed, edd: c = sigma
    ybar = np.zeros((3, 8))
    rules = [[(rule >> j) & 1 for j in range(3)] for rule in range(8)]  # 1: the P set
    v_prev = None
    out = []
    for k in range(len(record.t)):
        q, qd = record["q"][k], record["qd"][k]
        J = cf.jacobian(q)
        V = J @ qd
        A = np.zeros(3) if v_prev is None else (V - v_prev) / T
        v_prev = V
        e = record["X_d"][k] - cf.position(q)
        ed = record["V_d"][k] - V
        edd = record["A_d"][k] - A
        Jh = scale * J
        s = np.linalg.solve(Jh, edd + kd * ed + kp * e)
        v = np.linalg.solve(Jh, record["A_d"][k] + kd * ed + kp * e)
        for i in range(3):
            u = np.array([e[i], ed[i], edd[i]])
            log_mu = np.stack(
                [-(((u + centers) / centers) ** 2), -(((u - centers) / centers) ** 2)]
            )
            log_z = np.array([sum(log_mu[bits[j], j] for j in range(3)) for bits in rules])
            w = np.exp(log_z - log_z.max())
            w /= w.sum()
            v[i] += ybar[i] @ w
            ybar[i] += alpha * w * s[i]
        out.append(v)
    return np.array(out)


def test_the_default_law_is_the_papers_law_written_out_independently() -> None:
    """``voltage_scale: 1`` (the default) is the paper's law: the compiled run's commanded
    voltages equal the paper's equations evaluated here on the recorded measurements."""
    result = _build(SIM1, {"duration": 1.0}).run()
    expected = _papers_law(result, 1e-3)
    np.testing.assert_allclose(result["v_cmd"], expected, rtol=1e-9, atol=1e-9)


def test_an_identity_voltage_scale_is_the_default_law_to_the_bit() -> None:
    plain = _build(SIM1, {"duration": 1.0}).run()
    eye = _build(SIM1, {"duration": 1.0, "controller.voltage_scale": np.eye(3).tolist()}).run()
    for name in ("q", "qd", "I", "v_cmd", "ybar"):
        assert np.array_equal(plain[name], eye[name]), name


def test_scaled_law_and_null_damping_agree_in_python_and_compiled() -> None:
    """A full voltage scale and the null-space damping after tick 0: both ticks, same record."""
    updates = {"duration": 0.3, "robot.name": "panda"}
    fast = _build(CONFIGS / "panda_circle.yaml", updates)
    slow = _build(CONFIGS / "panda_circle.yaml", updates)
    assert isinstance(fast.auto, AutoGains) and fast.auto.d_null > 0
    assert np.count_nonzero(np.asarray(fast.auto.voltage_scale) - np.diag(
        np.diag(fast.auto.voltage_scale))) > 0  # fmt: skip
    c = slow.controller  # the numpy evaluation of the law, in the Python loop
    assert isinstance(c, FuzzyTaskSpaceController)
    slow.controller = FuzzyReference(c.robot, c.motors, c.T, c.params, c.task, compiled=False)
    a = fast.run()
    b = slow.run()
    assert a.meta["loop"] != b.meta["loop"]
    for name in ("v_cmd", "q", "ybar"):
        np.testing.assert_allclose(a[name], b[name], rtol=1e-8, atol=1e-9)


# --- the linearised plant against the motor's closed form -------------------------------------


def test_linearised_plant_has_the_motor_circuit_and_a_zoh_discretisation() -> None:
    exp = _build(SIM1, {"duration": 0.01})
    robot, m = exp.robot, exp.motors
    q = exp.x0[:3]
    T = 1e-3
    A, B, Ad, Bd = linearise_plant(robot, m, q, T)
    n = 3
    D = robot.mass_matrix(q) + np.diag(m.J / m.r**2)
    for i in range(n):
        assert A[2 * n + i, 2 * n + i] == pytest.approx(-m.R[i] / m.L[i], rel=1e-6)
        assert A[2 * n + i, n + i] == pytest.approx(-m.Kb[i] / (m.r[i] * m.L[i]), rel=1e-6)
        assert B[2 * n + i, i] == pytest.approx(1.0 / m.L[i], rel=1e-6)
    # qdd = D^-1 (Km I / r - B qd / r^2) at rest, so d qdd / d I = D^-1 diag(Km / r)
    np.testing.assert_allclose(A[n : 2 * n, 2 * n :], np.linalg.solve(D, np.diag(m.Km / m.r)),
                               rtol=1e-6, atol=1e-9)  # fmt: skip
    np.testing.assert_allclose(A[:n, n : 2 * n], np.eye(n), atol=1e-9)
    ad, bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(3 * n), np.zeros((3 * n, n))), T)
    np.testing.assert_allclose(Ad, ad, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(Bd, bd, rtol=1e-9, atol=1e-12)


# --- the check against simulation -------------------------------------------------------------

CHECK_CASES = [
    ("paper, Sim 1", SIM1, {}, "stable", "completed"),
    # kd 200 asks 48.9 V of joint 2 at the first tick (v_max 40 V): a start in saturation
    ("kd = 200, no adaptation", SIM1, {"controller.kd": 200.0, "controller.alpha": 0.0},
     "at risk", "completed"),
    ("kd = 150, no adaptation", SIM1, {"controller.kd": 150.0, "controller.alpha": 0.0},
     "stable", "completed"),
    ("kd = 300, no adaptation", SIM1, {"controller.kd": 300.0, "controller.alpha": 0.0},
     "unstable", "diverged"),
    ("kd = 1000", SIM1, {"controller.kd": 1000.0}, "unstable", "diverged"),
    ("UR3, the SCARA's gains", UR5, PAPER_GAINS_ON_UR3, "unstable", "diverged"),
    ("UR3, gains: auto", UR5,
     {"robot.name": "ur3", "controller": {"type": "fuzzy_task_space", "gains": "auto",
                                          "jacobian_scale": 0.8}},
     "stable", "completed"),
]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(
    ("config", "updates", "verdict", "status"),
    [case[1:] for case in CHECK_CASES],
    ids=[case[0] for case in CHECK_CASES],
)
def test_the_checks_verdict_is_what_the_run_does(
    config: str, updates: dict[str, Any], verdict: str, status: str
) -> None:
    exp = _build(config, {"duration": 3.0, **updates})
    report = exp.check()
    assert report is not None
    assert report.verdict == verdict, report.reason
    metrics = _run(exp)
    assert metrics["status"] == status, metrics.get("reason")


def test_gravity_a_motor_cannot_hold_is_refused_before_the_run(
    arm_files: dict[str, Path],
) -> None:
    # direct drive: 6.5 N m of stall torque against ~20 N m of gravity on the outstretched arm
    weak = {**MOTOR, "r": [0.0125, 1.0, 1.0]}
    robot = {
        "urdf": str(arm_files["arm3"]),
        "end_effector": "tool",
        "initial": {"q": [0, 0.3, 1.0]},
    }
    exp = _build(arm_files["config"], {"robot": robot, "motors": weak, "monitor.check_path": False})
    report = exp.check()
    assert report is not None and report.verdict == "unstable"
    assert "gravity: joint 'shoulder' needs" in report.reason and "cannot hold" in report.reason


def test_check_and_strict_run_exit_3_and_write_nothing(tmp_path: Path, capsys: Any) -> None:
    sets = [f"--set={k}={json.dumps(v)}" for k, v in PAPER_GAINS_ON_UR3.items()]
    assert main(["check", UR5, *sets]) == 3
    out = capsys.readouterr().out
    assert "verdict: unstable" in out and "spectral radius" in out
    assert main(["check", SIM1]) == 0
    assert "verdict: stable" in capsys.readouterr().out
    assert main(["run", UR5, *sets, "--strict", "--out", str(tmp_path), "--quiet"]) == 3
    err = capsys.readouterr().err
    assert "refused before the run" in err and "Traceback" not in err
    assert not any(tmp_path.iterdir())


# --- honest statuses ----------------------------------------------------------------------------


def test_an_unstable_run_is_diverged_exit_3_and_its_summary_is_strict_json(
    tmp_path: Path, capsys: Any
) -> None:
    sets = [f"--set={k}={json.dumps(v)}" for k, v in PAPER_GAINS_ON_UR3.items()]
    code = main(["run", UR5, *sets, "--set", "duration=2", "--out", str(tmp_path), "--quiet",
                 "--no-figures", "--no-playback"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 3
    assert "warning: check: unstable: with the estimator frozen the linearised loop grows" in (
        captured.err
    )
    assert "the run diverged: a motor sat at its voltage limit" in captured.err
    (folder,) = tmp_path.iterdir()
    summary_ = _strict_json(folder / "summary.json")
    assert summary_["status"] == "diverged"
    assert "monitor.saturation_max" in summary_["reason"]
    assert summary_["check"]["verdict"] == "unstable"
    assert "status:     diverged" in captured.out


def test_summary_json_has_no_nan_when_a_metric_is_undefined(tmp_path: Path) -> None:
    # 0.05 s: no tick after 0.1 s, so the late voltage maximum is undefined
    code = main(["run", SIM1, "--set", "duration=0.05", "--out", str(tmp_path), "--quiet",
                 "--no-figures", "--no-playback"])  # fmt: skip
    assert code == 0
    (folder,) = tmp_path.iterdir()
    summary_ = _strict_json(folder / "summary.json")
    assert summary_["voltage_max_abs_after_100ms_v"] is None
    assert summary_["status"] == "completed"


def test_divergence_thresholds_are_configurable() -> None:
    exp = _build(SIM1, {"duration": 2.0, "monitor.error_min": 1e-5,
                        "monitor.error_max_ratio": 1e-4})  # fmt: skip
    metrics = _run(exp)  # 0.2 mm of error is beyond a bound of 0.02 mm
    assert metrics["status"] == "diverged"
    assert "monitor.error_max_ratio" in metrics["reason"]


# --- gains: auto on many arms -------------------------------------------------------------------

AUTO_ARMS: dict[str, dict[str, Any]] = {
    "scara": {},
    "ur5": {"robot": {"name": "ur5"}},
    "panda": {"robot": {"name": "panda"}},
    "ur3": {"robot": {"name": "ur3"}},
    "z1": {"robot": {"name": "z1"}},
    "kinova (continuous joints)": {"robot": {"name": "kinova"}},
    "so101": {"robot": {"name": "so101"}},
    "xarm7": {"robot": {"name": "xarm7"}},
    "3-DOF arm, 80-125:1 gears": {"urdf": "arm3", "motors": {**MOTOR, "r": [1/80, 1/100, 1/125]}},
    "3-DOF arm, 10:1 gears": {"urdf": "arm3", "motors": {**MOTOR, "r": 0.1}},
    "4-DOF lift arm, heavy gears": {
        "urdf": "lift4", "motors": {**MOTOR, "r": [0.01, 0.002, 0.01, 0.0125]}},
}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("arm", list(AUTO_ARMS))
def test_gains_auto_tracks_on_the_first_run(arm: str, arm_files: dict[str, Path]) -> None:
    case = dict(AUTO_ARMS[arm])
    if arm == "scara":
        config: str | Path = SIM1
        updates: dict[str, Any] = {"controller": ANY_ARM["controller"]}
    else:
        config = arm_files["config"]
        updates = {}
        if "urdf" in case:
            updates["robot"] = {"urdf": str(arm_files[case.pop("urdf")]), "end_effector": "tool"}
        updates.update(case)
    exp = _build(config, updates)
    assert exp.auto is not None
    report = exp.check()
    assert report is not None
    assert report.verdict in ("stable", "at risk"), report.reason
    metrics = _run(exp)
    assert metrics["status"] == "completed", metrics.get("reason") or metrics.get("error")
    assert metrics["tracking_rms_last_half_m"] < 0.5e-3
    assert metrics["tracking_max_last_half_m"] < 1e-3
    assert metrics["voltage_max_abs_after_100ms_v"] < 40.0
    assert metrics["gains"]["rule"] == exp.auto.rule


def test_a_pose_task_whose_orientation_runs_away_is_diverged() -> None:
    exp = _build(CONFIGS / "ur5_pose.yaml", {"duration": 1.0,
                                              "monitor.orientation_error_max": 1e-7})  # fmt: skip
    metrics = _run(exp)
    assert metrics["status"] == "diverged"
    assert "monitor.orientation_error_max" in metrics["reason"]


def test_the_pose_task_tracks_under_a_millimetre_and_a_milliradian() -> None:
    exp = _build(CONFIGS / "ur5_pose.yaml", {})
    metrics = _run(exp)
    assert metrics["status"] == "completed"
    assert metrics["tracking_max_last_half_m"] < 1e-3
    assert metrics["orientation_max_last_half_rad"] < 1e-3


@pytest.mark.slow
def test_auto_states_its_choice_and_the_run_folder_reruns_it(tmp_path: Path) -> None:
    out1, out2 = tmp_path / "a", tmp_path / "b"
    base = ["--set", "robot.name=ur3", "--set", "duration=2", "--quiet", "--no-figures",
            "--no-playback"]  # fmt: skip
    auto = ["--set", "controller={type: fuzzy_task_space, gains: auto, jacobian_scale: 0.8}"]
    assert main(["run", UR5, *base, *auto, "--out", str(out1)]) == 0
    (first,) = out1.iterdir()
    config = yaml.safe_load((first / "config.yaml").read_text())
    ctrl = config["controller"]
    assert ctrl["gains"] == "auto"
    assert ctrl["kd"] == pytest.approx(0.5 / (0.0005 + 0.003))  # rule 2, T = 1 ms, L/R = 3 ms
    assert ctrl["kp"] == pytest.approx(ctrl["kd"] ** 2 / 4)
    assert np.asarray(ctrl["voltage_scale"]).shape == (6, 6)
    chosen = _strict_json(first / "summary.json")
    assert chosen["gains"]["kd"] == pytest.approx(ctrl["kd"])
    assert main(["run", str(first / "config.yaml"), "--quiet", "--no-figures", "--no-playback",
                 "--out", str(out2)]) == 0  # fmt: skip
    (second,) = out2.iterdir()
    again = _strict_json(second / "summary.json")
    assert again["tracking_rms_last_half_m"] == pytest.approx(
        chosen["tracking_rms_last_half_m"], rel=1e-9
    )


def test_explicit_gains_are_kept_by_auto() -> None:
    exp = _build(SIM1, {"duration": 0.5, "controller.gains": "auto"})  # Sim 1 sets kp, kd, alpha
    assert isinstance(exp.auto, AutoGains)
    assert (exp.auto.kp, exp.auto.kd, exp.auto.alpha) == (388.0, 108.0, 0.285)
    assert "kd = 108 1/s (from the config)" in exp.auto.rule
    sigma = np.asarray(exp.auto.voltage_scale)
    q0 = exp.x0[:3]
    np.testing.assert_allclose(sigma, model_voltage_scale(exp.robot, exp.motors, q0))


def test_auto_stiffens_the_null_space_near_a_limit_and_keeps_a_posture_the_config_sets() -> None:
    # the Panda's last joint started 0.2 rad from its limit, a 3-tick sensor delay (rule 5)
    near = ["robot.initial.q=[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 2.7]",
            "uncertainty.sensor.delay_ticks=3", "duration=2"]  # fmt: skip
    exp = Experiment.build(load_config(CONFIGS / "panda_circle.yaml", near))
    assert isinstance(exp.auto, AutoGains) and exp.null_space_motion is not None
    start = (exp.auto.kd / 5.0) ** 2  # the rule's posture before it is stiffened
    steps = round(math.log(exp.auto.k_null / start, 4))
    assert steps >= 1 and exp.auto.k_null == pytest.approx(start * 4**steps)
    assert exp.auto.d_null == pytest.approx(2.0 * exp.auto.kd / 5.0 * 2**steps)
    assert f"stiffened {4**steps} times" in exp.auto.rule
    assert exp.controller_params.null_space.gain == exp.auto.k_null
    # the same posture set by the config is kept, and comes closer to the limit
    null = f"controller.null_space={{gain: {start!r}, damping: {2.0 * exp.auto.kd / 5.0!r}}}"
    kept = Experiment.build(load_config(CONFIGS / "panda_circle.yaml", [*near, null]))
    assert isinstance(kept.auto, AutoGains) and kept.null_space_motion is not None
    assert "stiffened" not in kept.auto.rule and kept.auto.k_null == pytest.approx(start)
    assert kept.null_space_motion.margin < exp.null_space_motion.margin


def test_ready_is_dexterous_inside_the_limits_and_the_path_is_reachable(
    arm_files: dict[str, Path],
) -> None:
    for name in ("ur5", "panda", "kinova"):
        exp = _build(arm_files["config"], {"robot": {"name": name}, "duration": 1.0})
        robot = exp.robot
        q0 = exp.x0[: robot.nq]
        lower = np.where(np.isfinite(robot.lower_limits), robot.lower_limits, -math.pi)
        upper = np.where(np.isfinite(robot.upper_limits), robot.upper_limits, math.pi)
        margin = 0.1 * (upper - lower)
        assert np.all(q0 >= lower + margin - 1e-12) and np.all(q0 <= upper - margin + 1e-12)
        X, _, J = exp.task.kinematics(q0)
        assert X[2] > _first_joint_height(robot)  # not down through the table
        assert np.linalg.svd(J, compute_uv=False)[-1] > 0.05  # [m/rad]: far from singular
        assert exp.path_check is not None and np.min(exp.path_check.sigma_min) > 1e-3
