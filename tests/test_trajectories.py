"""Trajectories: analytic derivatives against finite differences; the circle against eq. 33."""

from __future__ import annotations

import numpy as np
import pytest

from voltarm.trajectories import Circle, Line, PointToPoint, Trajectory, Waypoints

H = 1e-5

TRAJECTORIES: dict[str, Trajectory] = {
    "circle_xy": Circle([0.75, 0.65, 0.0], 0.1, 6.0, "xy", np.pi),
    "circle_yz_cw": Circle([0.1, 0.2, 0.3], 0.05, 2.5, "yz", 0.3, direction=-1),
    "line": Line([0.6, 0.6, 0.0], [0.8, 0.5, 0.1], 2.0, start_time=0.5),
    "p2p": PointToPoint([[0.6, 0.6, 0], [0.8, 0.6, 0], [0.8, 0.4, 0.1]], [1.0, 1.5], dwell=0.3),
    "waypoints": Waypoints(
        [[0.6, 0.6, 0.0], [0.7, 0.7, 0.05], [0.8, 0.6, 0.0], [0.7, 0.5, -0.05]], [0, 1, 2.2, 3]
    ),
}


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_derivatives_match_finite_differences(name: str) -> None:
    traj = TRAJECTORIES[name]
    t = np.linspace(0.013, 3.9, 301)
    _, v, a = traj.evaluate(t)
    xp, vp, _ = traj.evaluate(t + H)
    xm, vm, _ = traj.evaluate(t - H)
    np.testing.assert_allclose(v, (xp - xm) / (2 * H), atol=1e-7, rtol=0)
    np.testing.assert_allclose(a, (vp - vm) / (2 * H), atol=1e-5, rtol=0)


def test_circle_is_eq33() -> None:
    t = np.arange(0, 12.0, 0.001)
    x, v, a = TRAJECTORIES["circle_xy"].evaluate(t)
    expected = np.stack(
        [0.75 - 0.1 * np.cos(np.pi * t / 3), 0.65 - 0.1 * np.sin(np.pi * t / 3), 0 * t], axis=1
    )
    np.testing.assert_allclose(x, expected, atol=1e-15)
    w = np.pi / 3
    np.testing.assert_allclose(
        v, np.stack([0.1 * w * np.sin(w * t), -0.1 * w * np.cos(w * t), 0 * t], 1), atol=1e-15
    )
    np.testing.assert_allclose(
        a, np.stack([0.1 * w**2 * np.cos(w * t), 0.1 * w**2 * np.sin(w * t), 0 * t], 1), atol=1e-15
    )


def test_min_jerk_line_rests_at_both_ends_and_holds() -> None:
    line = TRAJECTORIES["line"]
    x, v, a = line.evaluate(np.array([0.0, 0.5, 1.5, 2.5, 9.0]))
    np.testing.assert_allclose(x[0], [0.6, 0.6, 0.0])
    np.testing.assert_allclose(x[2], [0.7, 0.55, 0.05])  # halfway in time is halfway in space
    np.testing.assert_allclose(x[3:], [[0.8, 0.5, 0.1]] * 2)
    assert np.all(v[[0, 1, 3, 4]] == 0) and np.all(a[[0, 1, 3, 4]] == 0)
    # Peak speed of a minimum-jerk move: 15/8 * distance / duration.
    dist = np.linalg.norm([0.2, -0.1, 0.1])
    assert np.linalg.norm(v[2]) == pytest.approx(15 / 8 * dist / 2.0)


def test_point_to_point_dwells_at_each_point() -> None:
    p2p = TRAJECTORIES["p2p"]
    x, v, _ = p2p.evaluate(np.array([1.0, 1.15, 1.3, 2.8, 5.0]))
    np.testing.assert_allclose(x[:3], [[0.8, 0.6, 0.0]] * 3)
    assert np.all(v[:3] == 0)
    np.testing.assert_allclose(x[3:], [[0.8, 0.4, 0.1]] * 2)


def test_waypoints_pass_through_points_at_rest_at_ends() -> None:
    wp = TRAJECTORIES["waypoints"]
    assert isinstance(wp, Waypoints)
    x, v, _ = wp.evaluate(np.array([0.0, 1.0, 2.2, 3.0, 4.0]))
    np.testing.assert_allclose(x[:4], wp.points, atol=1e-15)
    np.testing.assert_allclose(v[[0, 3, 4]], 0.0, atol=1e-14)
    np.testing.assert_allclose(x[4], wp.points[-1])
