"""Jacobian and Jdot qd against central finite differences, on the SCARA, the UR5 and the Panda."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SCARA_URDF
from voltarm import Robot

EPS = 1e-6


def _robots() -> dict[str, Robot]:
    return {
        "scara": Robot.from_urdf(SCARA_URDF, "tool0", {"joint4": 0.0}),
        "ur5": Robot.from_example_robot_data("ur5"),
        "panda": Robot.from_example_robot_data("panda"),
    }


ROBOTS = _robots()


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_jacobian_matches_finite_differences(name: str) -> None:
    robot = ROBOTS[name]
    rng = np.random.default_rng(3)
    lo, hi = robot.lower_limits, robot.upper_limits
    for _ in range(20):
        q = rng.uniform(np.maximum(lo, -3.0), np.minimum(hi, 3.0))
        J = robot.task_jacobian(q)
        fd = np.empty_like(J)
        for i in range(robot.nv):
            dq = np.zeros(robot.nv)
            dq[i] = EPS
            fd[:, i] = (robot.task_position(q + dq) - robot.task_position(q - dq)) / (2 * EPS)
        np.testing.assert_allclose(J, fd, atol=1e-8, rtol=0)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_bias_acceleration_matches_finite_differences(name: str) -> None:
    robot = ROBOTS[name]
    rng = np.random.default_rng(4)
    lo, hi = robot.lower_limits, robot.upper_limits
    for _ in range(20):
        q = rng.uniform(np.maximum(lo, -3.0), np.minimum(hi, 3.0))
        qd = rng.uniform(-1.0, 1.0, robot.nv)
        # d/dt [J(q + t qd) qd] at t = 0
        fd = (
            (robot.task_jacobian(q + EPS * qd) - robot.task_jacobian(q - EPS * qd)) @ qd / (2 * EPS)
        )
        np.testing.assert_allclose(robot.task_bias_acceleration(q, qd), fd, atol=1e-7, rtol=0)


def test_example_robot_data_arms_load() -> None:
    assert ROBOTS["ur5"].nv == 6
    assert ROBOTS["panda"].nv == 7  # fingers locked
    assert ROBOTS["panda"].end_effector == "panda_hand_tcp"
