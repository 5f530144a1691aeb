"""The SCARA URDF through Pinocchio against docs/scara.md's closed form, at 200 random states."""

from __future__ import annotations

import numpy as np
import pytest

import scara_closed_form as cf
from conftest import SCARA_URDF
from voltarm import Robot
from voltarm.robot import Task

N_STATES = 200
TOL = 1e-9


@pytest.fixture(scope="module")
def states() -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(7)
    return [cf.random_state(rng) for _ in range(N_STATES)]


def test_structure(scara: Robot) -> None:
    assert (scara.nq, scara.nv) == (3, 3)
    assert scara.joint_names == ["joint1", "joint2", "joint3"]
    assert [j.kind for j in scara.joints] == ["revolute", "revolute", "prismatic"]
    np.testing.assert_allclose(scara.lower_limits, [-2.5, -2.6, 0.0])
    np.testing.assert_allclose(scara.upper_limits, [2.5, 2.6, 0.4])
    assert "tool0" in scara.frame_names


def test_mass_matrix(scara: Robot, states: list) -> None:
    for q, _ in states:
        np.testing.assert_allclose(scara.mass_matrix(q), cf.mass_matrix(q), atol=TOL, rtol=0)


def test_coriolis(scara: Robot, states: list) -> None:
    for q, qd in states:
        np.testing.assert_allclose(scara.coriolis(q, qd), cf.coriolis(q, qd), atol=TOL, rtol=0)


def test_gravity(scara: Robot, states: list) -> None:
    for q, _ in states:
        np.testing.assert_allclose(scara.gravity(q), cf.gravity(q), atol=TOL, rtol=0)


def test_task_position_and_jacobian(scara: Robot, states: list) -> None:
    for q, _ in states:
        np.testing.assert_allclose(scara.task_position(q), cf.position(q), atol=TOL, rtol=0)
        np.testing.assert_allclose(scara.task_jacobian(q), cf.jacobian(q), atol=TOL, rtol=0)


def test_bias_acceleration_closed_form(scara: Robot, states: list) -> None:
    # Jdot qd of the closed form: d/dt of J(q(t)) qd, with J linear in sin/cos of q1, q1 + q2.
    for q, qd in states[:50]:
        q1, q2, _ = q
        w1, w12 = qd[0], qd[0] + qd[1]
        expected = np.array(
            [
                -cf.A1 * np.cos(q1) * w1**2 - cf.A2 * np.cos(q1 + q2) * w12**2,
                -cf.A1 * np.sin(q1) * w1**2 - cf.A2 * np.sin(q1 + q2) * w12**2,
                0.0,
            ]
        )
        np.testing.assert_allclose(scara.task_bias_acceleration(q, qd), expected, atol=TOL, rtol=0)


def test_inverse_kinematics_elbow_branch(scara: Robot) -> None:
    target = np.array([0.65, 0.65, 0.0])
    q = Task(scara).inverse_kinematics(target, q0=np.array([0.0, 1.0, 0.2]))
    assert q[1] > 0
    np.testing.assert_allclose(cf.position(q), target, atol=1e-10)


def test_locked_joint4_keeps_three_dof_and_rotates_tool() -> None:
    """Joint 4 lies on the tool axis: locking it at another value turns the tool, not the point."""
    q = np.array([0.4, -0.7, 0.15])
    rots = {}
    for value in (0.0, 1.0):
        robot = Robot.from_urdf(SCARA_URDF, "tool0", locked_joints={"joint4": value})
        assert robot.nv == 3 and robot.joint_names == ["joint1", "joint2", "joint3"]
        np.testing.assert_allclose(robot.task_position(q), cf.position(q), atol=TOL)
        rots[value] = robot.task_rotation(q)
    # The tool's yaw is q1 + q2 + q4 (rotations about z compose).
    for value, rot in rots.items():
        yaw = np.arctan2(rot[1, 0], rot[0, 0])
        assert yaw == pytest.approx(q[0] + q[1] + value, abs=1e-12)


def test_locked_joint3_moves_tool_point_with_its_value() -> None:
    q = np.array([0.3, 0.9, 0.0])  # joint1, joint2, joint4
    z = {}
    for value in (0.1, 0.35):
        robot = Robot.from_urdf(SCARA_URDF, "tool0", locked_joints={"joint3": value})
        assert robot.joint_names == ["joint1", "joint2", "joint4"]
        z[value] = robot.task_position(q)[2]
        np.testing.assert_allclose(
            robot.task_position(q), cf.position(np.array([q[0], q[1], value])), atol=TOL
        )
    assert z[0.1] - z[0.35] == pytest.approx(0.25, abs=1e-12)


def test_full_model_has_four_joints() -> None:
    robot = Robot.from_urdf(SCARA_URDF, "tool0")
    assert robot.nv == 4
