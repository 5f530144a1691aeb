"""Task definitions: which coordinates of the task frame the controller tracks.

- ``position``: the origin of the task frame, all of (x, y, z) or any subset of the axes;
- ``pose``: position (x, y, z) and orientation. The orientation error is the SO(3) logarithm
  ``e_o = log3(R_d R^T)`` in the world frame, whose rate is ``omega_d - omega`` to first order.

The desired position comes from the trajectory; the desired orientation of a pose task is fixed
(``orientation``, by default the tool's orientation at the initial configuration), so that its
desired angular velocity and acceleration are zero.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from voltarm.errors import InverseKinematicsError, StateError, TaskError
from voltarm.robot.kinematics import FrameKinematics
from voltarm.robot.model import Robot

FloatArray = np.ndarray

AXES = "xyz"


def orientation_error(R_desired: FloatArray, R: FloatArray) -> FloatArray:
    """``log3(R_d R^T)`` [rad], 3: the rotation (world frame) that takes R to R_d."""
    return np.array(pin.log3(R_desired @ R.T))


def orientation_error_jacobian(
    R_desired: FloatArray, R: FloatArray, J_angular: FloatArray
) -> FloatArray:
    """Jacobian of :func:`orientation_error` with respect to q, ``-Jlog3(R_e) J_w``, 3 x n.

    With ``R_e = R_d R^T`` and ``dR = [omega]x R``, ``R_e`` moves as ``R_e exp(-[omega]x dt)``, and
    ``Jlog3`` maps that local increment to the increment of the logarithm.
    """
    return -np.array(pin.Jlog3(R_desired @ R.T)) @ J_angular


def damped_solve(J: FloatArray, rhs: FloatArray, damping: float) -> FloatArray:
    """``J^+ rhs`` with the damped least-squares inverse of an m x n matrix.

    ``J^T (J J^T + lambda^2 I)^-1`` when m <= n (the minimum-norm solution, exact for a square
    invertible J with lambda = 0), ``(J^T J + lambda^2 I)^-1 J^T`` when m > n.

    Args:
        J: m x n matrix.
        rhs: m, or m x k right-hand sides.
        damping: lambda, in the units of J.
    """
    m, n = J.shape
    lam2 = damping * damping
    if m <= n:
        return J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(m), rhs)
    return np.linalg.solve(J.T @ J + lam2 * np.eye(n), J.T @ rhs)


class Task:
    """The tracked coordinates of a robot's task frame: their kinematics and inverse kinematics.

    It keeps its own :class:`~voltarm.robot.kinematics.FrameKinematics` (and so its own
    ``pinocchio.Data``): a task and the robot never overwrite each other's intermediate results.

    Args:
        robot: The arm (its ``end_effector`` is the task frame).
        kind: ``"position"`` or ``"pose"``.
        axes: For ``position``: the tracked axes, a subset of ``"xyz"`` (e.g. ``"xy"``).
        orientation: For ``pose``: the desired orientation (3 x 3); set it later with
            :meth:`set_orientation` (e.g. from the initial configuration).

    Raises:
        TaskError: On an unknown kind or axes.
    """

    def __init__(
        self,
        robot: Robot,
        kind: str = "position",
        axes: str | Sequence[str] = "xyz",
        orientation: FloatArray | None = None,
    ) -> None:
        if kind not in ("position", "pose"):
            raise TaskError("type", kind, "valid types: position, pose")
        axes = "".join(axes)
        if kind == "pose":
            axes = "xyz"
        if not axes or any(a not in AXES for a in axes) or len(set(axes)) != len(axes):
            raise TaskError("axes", axes, "give a subset of 'xyz', e.g. 'xy'")
        self.robot = robot
        self.kind = kind
        self.axes = axes
        self.rows = np.array([AXES.index(a) for a in axes])
        self.m = len(axes) + (3 if kind == "pose" else 0)
        self.R_desired = np.eye(3) if orientation is None else np.array(orientation, dtype=float)
        self.frame = FrameKinematics(robot.model, robot.frame_id)

    @property
    def labels(self) -> list[str]:
        """Names of the task coordinates, e.g. ``['x', 'y', 'z', 'rx', 'ry', 'rz']``."""
        return list(self.axes) + (["rx", "ry", "rz"] if self.kind == "pose" else [])

    def set_orientation(self, R: FloatArray) -> None:
        """Fix the desired orientation of a pose task."""
        self.R_desired = np.array(R, dtype=float)

    def kinematics(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """One kinematics pass: tool position [m] (3), orientation (3 x 3), task Jacobian (m x n).

        The Jacobian's rows are the selected linear rows, then (pose) the angular rows, all
        world-aligned at the task point.
        """
        x, R, J6 = self.frame.pose_and_jacobian(q)
        return x, R, (J6.copy() if self.kind == "pose" else J6[self.rows].copy())

    def position_error(self, x_desired: FloatArray, x: FloatArray) -> FloatArray:
        """Selected components of ``X_d - X`` [m]."""
        return (x_desired - x)[self.rows]

    def errors(
        self,
        x: FloatArray,
        R: FloatArray,
        V: FloatArray,
        A: FloatArray,
        x_d: FloatArray,
        v_d: FloatArray,
        a_d: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Task errors ``(e, ed, edd)``, each of length m.

        Args:
            x, R: Measured tool position and orientation.
            V, A: Measured task velocity ``J qd`` and acceleration (m each).
            x_d, v_d, a_d: Desired position, velocity, acceleration of the tool point (3 each).
        """
        rows = self.rows
        if self.kind == "position":
            return (x_d - x)[rows], v_d[rows] - V, a_d[rows] - A
        e = np.concatenate([x_d - x, orientation_error(self.R_desired, R)])
        ed = np.concatenate([v_d - V[:3], -V[3:]])
        edd = np.concatenate([a_d - A[:3], -A[3:]])
        return e, ed, edd

    def target_residual(self, q: FloatArray, x_d: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Task error at q toward the point ``x_d`` (and the fixed orientation) and the error's
        Jacobian, for inverse kinematics: ``(e, de/dq)``."""
        x, R, J = self.kinematics(q)
        if self.kind == "position":
            return (x_d - x)[self.rows], -J
        e = np.concatenate([x_d - x, orientation_error(self.R_desired, R)])
        dedq = np.vstack([-J[:3], orientation_error_jacobian(self.R_desired, R, J[3:])])
        return e, dedq

    def solve(
        self,
        x_d: FloatArray,
        q0: FloatArray,
        *,
        tol: float = 1e-9,
        max_iter: int = 100,
        damping: float = 1e-6,
    ) -> tuple[FloatArray, float]:
        """Damped Newton from ``q0`` toward the point ``x_d`` (and the fixed orientation), within
        the joint limits. Returns the joint positions and the final residual norm."""
        lo, hi = self.robot.lower_limits, self.robot.upper_limits
        q = np.clip(np.array(q0, dtype=float), lo, hi)
        err = np.inf
        for _ in range(max_iter):
            e, dedq = self.target_residual(q, x_d)
            err = float(np.linalg.norm(e))
            if err < tol:
                break
            q = np.clip(q + damped_solve(-dedq, e, damping), lo, hi)
        return q, err

    def inverse_kinematics(
        self,
        target: FloatArray,
        q0: FloatArray | None = None,
        *,
        tol: float = 1e-10,
        max_iter: int = 200,
        damping: float = 1e-6,
    ) -> FloatArray:
        """Joint positions that put the task point at ``target`` (damped Newton, within limits).

        Args:
            target: Desired task position [m], 3.
            q0: Starting guess; it selects the branch (e.g. the SCARA's elbow sign).
            tol: Residual tolerance [m, rad].
            max_iter: Iteration limit.
            damping: Levenberg-Marquardt damping [m].

        Returns:
            The joint positions.

        Raises:
            InverseKinematicsError: If the target is not reached within the joint limits.
        """
        robot = self.robot
        target = np.asarray(target, dtype=float).reshape(-1)
        if target.shape != (3,):
            raise StateError(f"target must have shape (3,), got {target.shape}")
        start = robot.neutral() if q0 is None else np.asarray(q0, dtype=float)
        q, err = self.solve(target, start, tol=tol, max_iter=max_iter, damping=damping)
        if err < tol:
            return q
        raise InverseKinematicsError(
            f"inverse kinematics of frame {robot.end_effector!r} did not reach "
            f"{np.round(target, 6).tolist()} m within the joint limits "
            f"(residual {err:.3g} m after {max_iter} iterations); the point may be out of reach"
            + robot.axis_hint(start)
        )
