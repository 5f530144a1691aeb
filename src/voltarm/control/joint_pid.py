"""Baseline: joint-space PID voltage control on the inverse kinematics of the path.

At every tick the desired joint positions ``q_d`` follow the desired task point by damped Newton
steps started from the previous tick's solution, ``qd_d = J(q_d)^+ V_d``, and

    v = kp (q_d - q) + ki integral(q_d - q) dt + kd (qd_d - qd) + (Kb / r) qd_d

(the last term, from the nominal motors, feeds the back-EMF of the desired speed forward).

The law's one implementation for position tasks is :func:`voltarm.kernels.laws.joint_pid_tick`;
:meth:`JointPIDController.law` is the numpy path for pose tasks and joints the kernels do not
know.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import TaskController, inverse
from voltarm.kernels import laws

FloatArray = np.ndarray


class JointPIDParams(ControllerParams):
    """Joint gains [V/rad, V/(rad s), V s/rad] and the inverse's damping [m/rad]."""

    kp: PositiveFloat = 2000.0
    ki: float = Field(default=20000.0, ge=0.0)
    kd: float = Field(default=20.0, ge=0.0)
    damping: float = Field(default=1e-4, ge=0.0)


@register("joint_pid", JointPIDParams)
class JointPIDController(TaskController):
    """Joint-space PID voltage control on the inverse kinematics of the path."""

    params: JointPIDParams
    extra = "q_d"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.reset()

    def _pid_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(warm, q_d, integral)`` of the law, shared by the compiled tick and the numpy path."""
        if not hasattr(self, "_pid_state"):
            n = self.robot.nv
            self._kb_r = np.array(self.motors.Kb / self.motors.r, dtype=float)
            self._pid_state = (np.zeros(1), np.zeros(n), np.zeros(n))
        return self._pid_state

    def _kernel(self) -> tuple[laws.JointPIDParams, laws.JointPIDState] | None:
        self._pid_arrays()
        if self.task.kind != "position":
            return None
        p, robot = self.params, self.robot
        prm = laws.JointPIDParams(
            self._law(), float(p.kp), float(p.ki), float(p.kd), self._kb_r,
            np.array(robot.lower_limits, dtype=float), np.array(robot.upper_limits, dtype=float),
        )  # fmt: skip
        return prm, laws.JointPIDState(self._task_state, *self._pid_state)

    def reset(self) -> None:
        """Forget the integral and the inverse-kinematics warm start."""
        super().reset()
        self._q_d: FloatArray | None = None
        warm, q_d, integral = self._pid_arrays()
        warm[0] = 0.0
        q_d[:] = 0.0
        integral[:] = 0.0
        self._integral = integral

    def law(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, J: FloatArray,
        e: FloatArray, ed: FloatArray, a_ref: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """See the module docstring."""
        p = self.params
        start = np.array(q) if self._q_d is None else self._q_d
        q_d, _ = self.task.solve(x_d, start, tol=1e-12, max_iter=5, damping=p.damping)
        self._q_d = q_d
        J_d = self.task.kinematics(q_d)[2]
        v_task = v_d[self.task.rows] if self.task.kind == "position" else np.r_[v_d, 0, 0, 0]
        qd_d = inverse(J_d, v_task, p.damping)
        err = q_d - q
        self._integral += err * self.T
        self.telemetry["q_d"][:] = q_d
        return p.kp * err + p.ki * self._integral + p.kd * (qd_d - qd) + self._kb_r * qd_d
