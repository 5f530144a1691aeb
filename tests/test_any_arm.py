"""Any URDF arm: a URDF written here, example-robot-data arms, non-square and pose tasks, the
damped least-squares path, and the refusal of unreachable or singular paths before a run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from conftest import CONFIGS, SCARA_URDF
from voltarm import MotorBank, Robot
from voltarm.analysis import summary
from voltarm.config import load_config
from voltarm.control import FuzzyTaskSpaceController
from voltarm.errors import ConfigError, MotorParameterError, TrajectoryError
from voltarm.experiment import Experiment
from voltarm.robot import Task, orientation_error, orientation_error_jacobian
from voltarm.runs import load_run

ARM_URDF = """<robot name="handmade">
  <link name="base"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="300" velocity="2"/></joint>
  <link name="turret">
    <inertial><origin xyz="0 0 0"/><mass value="4"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><cylinder radius="0.06" length="0.1"/></geometry>
      <material name="c"><color rgba="0.2 0.6 0.3 1"/></material></visual>
  </link>
  <joint name="shoulder" type="revolute"><parent link="turret"/><child link="upper"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="300" velocity="2"/></joint>
  <link name="upper">
    <inertial><origin xyz="0.25 0 0"/><mass value="3"/>
      <inertia ixx="0.005" iyy="0.06" izz="0.06" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.25 0 0"/><geometry><box size="0.5 0.05 0.05"/></geometry></visual>
  </link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="2.8" effort="150" velocity="2"/></joint>
  <link name="fore">
    <inertial><origin xyz="0.2 0 0"/><mass value="2"/>
      <inertia ixx="0.003" iyy="0.03" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.04 0.04"/></geometry></visual>
  </link>
  <joint name="tip" type="fixed"><parent link="fore"/><child link="tool"/>
    <origin xyz="0.4 0 0"/></joint>
  <link name="tool"/>
</robot>
"""


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "voltarm.cli", *args], capture_output=True, text=True, timeout=300
    )


@pytest.mark.slow
def test_a_urdf_written_here_runs_the_whole_pipeline(tmp_path: Path) -> None:
    (tmp_path / "arm.urdf").write_text(ARM_URDF)
    config = {
        "name": "handmade_circle",
        "robot": {"urdf": "arm.urdf", "end_effector": "tool", "initial": {"q": [0.3, -0.5, 1.2]}},
        # no motor table: the reference motor with gears sized from the effort limits
        # lighter gears than the SCARA's (r = 0.022, 0.043): a lower kd than the paper's 108
        "controller": {"type": "fuzzy_task_space", "kd": 40.0, "alpha": 0.05,
                       "jacobian_scale": 0.8},
        "trajectory": {"type": "circle", "relative": True, "center": [0, 0, 0], "radius": 0.05,
                       "period": 4.0, "plane": "xy", "phase_deg": 180},
        "duration": 4.0,
        "sampling_period": 0.001,
        "outputs": {"playback_fps": 15},
    }  # fmt: skip
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(config))
    res = _cli("run", str(tmp_path / "exp.yaml"), "--out", str(tmp_path / "runs"), "--quiet")
    assert res.returncode == 0, res.stderr
    (folder,) = list((tmp_path / "runs").iterdir())
    result, metrics = load_run(folder)
    assert metrics["status"] == "completed" and metrics["steps"] == 4000
    assert metrics["tracking_max_last_half_m"] < 2e-3
    assert (folder / "playback.html").stat().st_size > 100_000
    for name in ("voltages.png", "path_xy.png", "consequents.png"):
        assert (folder / "figures" / name).is_file()
    # the default motors: r = Km v_max / (R effort) = 6.5 N m / effort
    robot = Robot.from_urdf(tmp_path / "arm.urdf", "tool")
    motors = MotorBank.for_effort_limits(robot.joint_names, [300.0, 300.0, 150.0])
    np.testing.assert_allclose(motors.r, [6.5 / 300, 6.5 / 300, 6.5 / 150])
    assert result.meta["joint_names"] == ["yaw", "shoulder", "elbow"]


def test_default_motors_give_the_scara_its_own_table(scara: Robot, scara_motors: MotorBank) -> None:
    default = MotorBank.for_effort_limits(scara.joint_names, [j.effort for j in scara.joints])
    for p in ("R", "L", "Kb", "Km", "J", "B", "v_max"):
        np.testing.assert_array_equal(getattr(default, p), getattr(scara_motors, p))
    np.testing.assert_allclose(default.r, scara_motors.r, rtol=1e-15)


def test_per_joint_motor_mapping(scara: Robot) -> None:
    table: dict[str, Any] = dict(R=1.6, L=4.8e-3, Kb=0.26, Km=0.26, J=2e-4, B=1e-3, v_max=40.0)
    bank = MotorBank.create(
        joint_names=scara.joint_names, r={"joint3": 0.02, "joint1": 0.01, "joint2": 0.015}, **table
    )
    np.testing.assert_array_equal(bank.r, [0.01, 0.015, 0.02])
    with pytest.raises(MotorParameterError, match=r"no value for 'joint3'"):
        MotorBank.create(joint_names=scara.joint_names, r={"joint1": 0.01, "joint2": 0.1}, **table)


def _sim1(*overrides: str) -> dict[str, np.ndarray]:
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=1.0", *overrides]))
    return dict(exp.run().signals)


def test_damped_least_squares_with_zero_damping_equals_the_exact_inverse() -> None:
    exact = _sim1("controller.inverse=exact")
    dls = _sim1("controller.inverse=dls", "controller.damping=0.0")
    for name in ("q", "qd", "I", "v_cmd", "ybar"):
        np.testing.assert_allclose(dls[name], exact[name], rtol=1e-9, atol=1e-12, err_msg=name)
    damped = _sim1("controller.inverse=dls", "controller.damping=0.05")
    assert not np.allclose(damped["v_cmd"], exact["v_cmd"], rtol=1e-6)


def test_orientation_error_is_zero_at_the_target_and_its_jacobian_matches_fd() -> None:
    robot = Robot.from_example_robot_data("ur5")
    task = Task(robot, "pose")
    rng = np.random.default_rng(11)
    for _ in range(10):
        q = rng.uniform(-2.5, 2.5, robot.nv)
        _, R, J = task.kinematics(q)
        np.testing.assert_allclose(orientation_error(R, R), 0.0, atol=1e-12)
        R_d = R @ np.array(pin_exp(rng.normal(size=3) * 0.5))
        analytic = orientation_error_jacobian(R_d, R, J[3:])
        fd = np.empty((3, robot.nv))
        for i in range(robot.nv):
            dq = np.zeros(robot.nv)
            dq[i] = 1e-6
            Rp = task.kinematics(q + dq)[1]
            Rm = task.kinematics(q - dq)[1]
            fd[:, i] = (orientation_error(R_d, Rp) - orientation_error(R_d, Rm)) / 2e-6
        np.testing.assert_allclose(analytic, fd, atol=1e-7)


def pin_exp(w: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    return np.array(pin.exp3(w))


def test_unreachable_path_is_refused_before_the_run() -> None:
    line = "trajectory={type: line, start: [0.65, 0.65, 0.0], end: [1.4, 0.0, 0.0], duration: 4}"
    with pytest.raises(TrajectoryError) as info:
        Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", [line, "duration=4.0"]))
    msg = str(info.value)
    assert "out of reach at t = " in msg and "X_d = [" in msg
    t = float(msg.split("at t = ")[1].split(" s")[0])
    assert 1.5 < t < 4.0  # not at the start: where the line leaves the 1.2 m reach


def test_path_through_a_singularity_is_refused_before_the_run() -> None:
    # to the fully stretched arm (q2 = 0) and back: reachable, but J loses rank on the way
    p2p = ("trajectory={type: point_to_point, points: [[0.65, 0.65, 0.0], [1.2, 0.0, 0.0], "
           "[0.65, 0.65, 0.0]], segment_duration: 2.0}")  # fmt: skip
    with pytest.raises(TrajectoryError) as info:
        Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", [p2p, "duration=4.0"]))
    msg = str(info.value)
    assert "passes through a singularity at t = " in msg and "monitor.singular_value_min" in msg
    t = float(msg.split("at t = ")[1].split(" s")[0])
    assert 1.0 < t <= 2.0


def test_the_cli_refuses_it_in_one_line(tmp_path: Path) -> None:
    res = _cli(
        "run", str(CONFIGS / "scara_sim1.yaml"), "--out", str(tmp_path),
        "--set", "trajectory={type: line, start: [0.65, 0.65, 0], end: [1.5, 0, 0], duration: 2}",
    )  # fmt: skip
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "out of reach at t = " in res.stderr and not list(tmp_path.iterdir())


def test_swapping_the_robot_line_runs_the_paper_controller_on_another_arm() -> None:
    overrides = [
        "robot={name: ur5, initial: {q: [0.0, -1.3, 1.6, -1.9, -1.5708, 0.0]}}",
        "trajectory.relative=true",
        "duration=2.0",
    ]
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", overrides))
    assert isinstance(exp.controller, FuzzyTaskSpaceController)
    assert exp.robot.nv == 6 and exp.controller.premise == "joint"
    assert exp.controller.inverse == "dls"
    result = exp.run()
    assert result.completed and np.all(np.isfinite(result["q"]))
    # The paper's alpha = 0.285 suits the SCARA; on the UR5 (joint-space premise through Jh^+,
    # whose wrist rows are large) the adaptation must be slower to track.
    tuned = Experiment.build(
        load_config(CONFIGS / "scara_sim1.yaml", [*overrides, "controller.alpha=0.05"])
    )
    metrics = summary(tuned.run())
    assert metrics["saturation_fraction"] == 0.0
    assert metrics["tracking_max_last_half_m"] < 2e-3


def test_position_subset_task() -> None:
    """x and y only: the quill (joint 3) is left to the null-space posture term, and the fuzzy
    premise is the joint projection, which needs a slower adaptation than the paper's."""
    overrides = [
        "duration=1.0", "task={type: position, axes: xy}", "controller.alpha=0.01",
        "controller.null_space.gain=50",
    ]  # fmt: skip
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", overrides))
    assert isinstance(exp.controller, FuzzyTaskSpaceController)
    assert exp.task.m == 2 and exp.controller.inverse == "dls"
    assert exp.controller.premise == "joint"
    result = exp.run()
    assert result["e"].shape == (1000, 2)
    assert np.max(np.abs(result["e"][-200:])) < 1e-2
    assert np.max(np.abs(result["q"][:, 2] - result["q"][0, 2])) < 0.05  # held by the posture
    with pytest.raises(ConfigError, match=r"task.axes: 'xw'"):
        Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["task.axes=xw"]))


def test_condition_is_recorded_during_the_run() -> None:
    signals = _sim1()
    s = signals["sigma_min"]
    assert s.shape == (1000,) and np.all(s > 0.1)
    q2 = signals["q"][:, 1]
    # for the planar part of the SCARA the Jacobian loses rank as sin(q2) -> 0
    assert np.corrcoef(s, np.abs(np.sin(q2)))[0, 1] > 0.9


def test_robots_command_lists_the_arms() -> None:
    res = _cli("robots")
    assert res.returncode == 0
    rows = {ln.split()[0]: ln.split()[1] for ln in res.stdout.splitlines()[1:] if ln.strip()
            and not ln.startswith("use")}  # fmt: skip
    assert rows["ur5"] == "6" and rows["panda"] == "7"


def test_scara_urdf_is_still_square(scara: Robot) -> None:
    assert Robot.from_urdf(SCARA_URDF, "tool0", {"joint4": 0.0}).nv == 3
