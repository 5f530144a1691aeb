"""Pieces the baseline controllers share: task errors with the backward-difference acceleration,
the (damped) inverse of the task Jacobian, and the standard telemetry."""

from __future__ import annotations

from abc import abstractmethod

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.control.base import Controller, ControllerParams
from voltarm.robot import Robot, Task, damped_solve

FloatArray = np.ndarray


class TaskErrors:
    """``e, ed, edd`` of a task at each tick, with ``A_k = (V_k - V_{k-1}) / T`` (0 at k = 0)."""

    def __init__(self, task: Task, sampling_period: float) -> None:
        self.task = task
        self.T = float(sampling_period)
        self.reset()

    def reset(self) -> None:
        """Forget the previous task velocity."""
        self._v_prev: FloatArray | None = None

    def __call__(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, a_d: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(X, J, e, ed, edd, a_ref)``: tool position, task Jacobian, errors, and the desired
        task acceleration."""
        X, R, J = self.task.kinematics(q)
        V = J @ qd
        A = np.zeros_like(V) if self._v_prev is None else (V - self._v_prev) / self.T
        self._v_prev = V
        e, ed, edd = self.task.errors(X, R, V, A, x_d, v_d, a_d)
        return X, J, e, ed, edd, edd + A


def inverse(J: FloatArray, rhs: FloatArray, damping: float) -> FloatArray:
    """``J^-1 rhs`` for a square J without damping, else the damped least-squares ``J^+ rhs``."""
    if J.shape[0] == J.shape[1] and damping == 0.0:
        return np.linalg.solve(J, rhs)
    return damped_solve(J, rhs, damping)


def task_telemetry(m: int) -> dict[str, FloatArray]:
    """The signals every task-space controller publishes."""
    return {
        "X": np.zeros(3),
        "e": np.zeros(m),
        "ed": np.zeros(m),
        "edd": np.zeros(m),
        "sigma_min": np.zeros(()),
    }


def publish(
    tel: dict[str, FloatArray], X: FloatArray, J: FloatArray, e: FloatArray, ed: FloatArray,
    edd: FloatArray,
) -> None:  # fmt: skip
    """Write the standard signals of one tick."""
    tel["X"][:] = X
    tel["e"][:] = e
    tel["ed"][:] = ed
    tel["edd"][:] = edd
    tel["sigma_min"][...] = np.linalg.svd(J, compute_uv=False)[-1]


class TaskController(Controller):
    """Base of the task-space baselines: the task, its errors and the standard telemetry.

    Subclasses implement :meth:`law` and may extend :meth:`reset`.
    """

    def __init__(
        self, robot: Robot, motors: MotorBank, sampling_period: float, params: ControllerParams,
        task: Task | None = None,
    ) -> None:  # fmt: skip
        super().__init__(robot, motors, sampling_period)
        self.params = params
        self.task = task if task is not None else Task(robot)
        self.errors = TaskErrors(self.task, sampling_period)
        self.telemetry = task_telemetry(self.task.m)

    def reset(self) -> None:
        """Forget the previous task velocity."""
        self.errors.reset()

    def step(
        self, t: float, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """Measure the task errors, publish them, apply :meth:`law`."""
        X, J, e, ed, edd, a_ref = self.errors(q, qd, x_d, v_d, a_d)
        publish(self.telemetry, X, J, e, ed, edd)
        return self.law(q, qd, x_d, v_d, J, e, ed, a_ref)

    @abstractmethod
    def law(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, J: FloatArray,
        e: FloatArray, ed: FloatArray, a_ref: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """The voltages [V] from the measured state and the task errors of this tick."""
