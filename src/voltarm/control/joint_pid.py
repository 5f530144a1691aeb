"""Baseline: joint-space PID voltage control on the inverse kinematics of the path.

At every tick the desired joint positions ``q_d`` follow the desired task point by damped Newton
steps started from the previous tick's solution (5 steps at most, tolerance 1e-12, within the
joint limits), ``qd_d = J(q_d)^+ V_d``, and

    v = kp (q_d - q) + ki integral(q_d - q) dt + kd (qd_d - qd) + (Kb / r) qd_d

(the last term, from the nominal motors, feeds the back-EMF of the desired speed forward; the
integral is the sum of ``(q_d - q) T``).

The law's one implementation is :func:`voltarm.kernels.laws.joint_pid_law`; on position tasks
the compiled tick :func:`~voltarm.kernels.laws.joint_pid_tick` also solves the inverse
kinematics, on pose tasks :meth:`voltarm.robot.Task.solve` does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import FloatArray, TaskController
from voltarm.kernels import laws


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

    def _has_tick(self) -> bool:
        return self.task.kind == "position"

    def _kernel(self) -> tuple[laws.JointPIDParams, laws.JointPIDState]:
        p, robot, n = self.params, self.robot, self.robot.nv
        kb_r = np.asarray(self.motors.Kb, dtype=float) / np.asarray(self.motors.r, dtype=float)
        prm = laws.JointPIDParams(
            self._law(), float(p.kp), float(p.ki), float(p.kd), kb_r,
            np.array(robot.lower_limits, dtype=float), np.array(robot.upper_limits, dtype=float),
        )  # fmt: skip
        return prm, laws.JointPIDState(self._task_state, np.zeros(1), np.zeros(n), np.zeros(n))

    def reset(self) -> None:
        """Forget the integral and the inverse-kinematics warm start."""
        super().reset()
        st = self._kernel_state
        st.warm[0] = 0.0
        st.q_d[:] = 0.0
        st.integral[:] = 0.0

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray
    ) -> None:
        st, n, damping = self._kernel_state, self.n, float(self.params.damping)
        start = st.q_d.copy() if st.warm[0] > 0.5 else x[:n].copy()
        q_d, _ = self.task.solve(x_d, start, tol=1e-12, max_iter=5, damping=damping)
        J_d = np.ascontiguousarray(self.task.kinematics(q_d)[2])
        v_task = v_d[self.task.rows] if self.task.kind == "position" else np.r_[v_d, 0, 0, 0]
        laws.joint_pid_law(0, x, np.ascontiguousarray(q_d), J_d,
                           np.ascontiguousarray(v_task, dtype=float).reshape(-1, 1),
                           self._kernel_params, st, self._log1)  # fmt: skip
