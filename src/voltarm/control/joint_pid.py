"""Baseline: joint-space PID voltage control on the inverse kinematics of the path.

At every tick the desired joint positions ``q_d`` follow the desired task point by damped Newton
steps started from the previous tick's solution (5 steps at most, tolerance 1e-12, within the
joint limits), ``qd_d = J(q_d)^+ V_d``, and

    v = kp (q_d - q) + ki integral(q_d - q) dt + kd (qd_d - qd) + (Kb / r) qd_d

(the last term, from the nominal motors, feeds the back-EMF of the desired speed forward; the
integral is the sum of ``(q_d - q) T``).

The law's one implementation is :func:`joint_pid_law`; on position tasks the compiled tick
:func:`joint_pid_tick` also solves the inverse kinematics, on pose tasks
:meth:`voltarm.robot.Task.solve` does.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import FloatArray, TaskController, TaskLog, TaskState, measure_into
from voltarm.kernels.dispatch import register_tick
from voltarm.kernels.jit import inner
from voltarm.kernels.rigid_body import frame_kinematics
from voltarm.kernels.task import TaskKernel, TaskLaw, damped_apply, inverse_apply
from voltarm.kernels.tree import Tree


class JointPIDParams(ControllerParams):
    """Joint gains [V/rad, V/(rad s), V s/rad] and the inverse's damping [m/rad]."""

    kp: PositiveFloat = 2000.0
    ki: float = Field(default=20000.0, ge=0.0)
    kd: float = Field(default=20.0, ge=0.0)
    damping: float = Field(default=1e-4, ge=0.0)


class JointPIDKernelParams(NamedTuple):
    """Joint gains ``kp, ki, kd``, the back-EMF feed-forward ``Kb / r`` (n,), joint limits of the
    inverse kinematics (n,) each, and the task/inverse of the law (its damping is the IK's)."""

    law: TaskLaw
    kp: float
    ki: float
    kd: float
    kb_r: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class JointPIDState(NamedTuple):
    """The task measurement's memory, ``warm[0]`` 1.0 once ``q_d`` holds a solution, the
    inverse kinematics' last solution ``q_d`` (n,) and the integral (n,)."""

    task: TaskState
    warm: np.ndarray
    q_d: np.ndarray
    integral: np.ndarray


@njit(cache=True, error_model="numpy")
def _norm(v: np.ndarray) -> float:  # pragma: no cover - compiled
    acc = 0.0
    for i in range(v.shape[0]):
        acc += v[i] * v[i]
    return np.sqrt(acc)


@njit(cache=True, error_model="numpy")
def _position_jacobian(
    q: np.ndarray, tree: Tree, task: TaskKernel
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Tool position and the position task's Jacobian (its rows of J6) at q."""
    pf, _, J6 = frame_kinematics(q, task.frame_joint, task.frame_rot, task.frame_pos, tree)
    rows = task.rows
    m = rows.shape[0]
    n = q.shape[0]
    J = np.empty((m, n))
    for i in range(m):
        for c in range(n):
            J[i, c] = J6[rows[i], c]
    return pf, J


@inner
def joint_pid_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: JointPIDKernelParams, st: JointPIDState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """Inverse kinematics of ``X_d`` (5 damped Newton steps within the limits, tolerance
    1e-12, from the previous solution), ``qd_d = J(q_d)^+ V_d``, then
    ``v = kp (q_d - q) + ki integral + kd (qd_d - qd) + (Kb / r) qd_d``."""
    measure_into(k, x, X_d, V_d, A_d, tree, prm.law, st.task, log)
    n = tree.parent.shape[0]
    task = prm.law.task
    rows = task.rows
    m = rows.shape[0]
    lam = prm.law.damping
    qk = np.empty(n)
    for i in range(n):
        start = st.q_d[i] if st.warm[0] > 0.5 else x[i]
        qk[i] = min(max(start, prm.lower[i]), prm.upper[i])
    res = np.empty((m, 1))
    for _ in range(5):
        pf, J = _position_jacobian(qk, tree, task)
        for i in range(m):
            res[i, 0] = X_d[k, rows[i]] - pf[rows[i]]
        if _norm(res[:, 0]) < 1e-12:
            break
        step = damped_apply(J, res, lam)
        for i in range(n):
            qk[i] = min(max(qk[i] + step[i, 0], prm.lower[i]), prm.upper[i])
    _, J_d = _position_jacobian(qk, tree, task)
    v_task = np.empty((m, 1))
    for i in range(m):
        v_task[i, 0] = V_d[k, rows[i]]
    joint_pid_law(k, x, qk, J_d, v_task, prm, st, log)


@njit(cache=True, error_model="numpy")
def joint_pid_law(
    k: int, x: np.ndarray, q_d: np.ndarray, J_d: np.ndarray, v_task: np.ndarray,
    prm: JointPIDKernelParams, st: JointPIDState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """From the inverse kinematics' ``q_d``, the task Jacobian there and the desired task
    velocity ``v_task`` (m, 1): ``qd_d = J_d^+ v_task`` and
    ``v = kp (q_d - q) + ki integral + kd (qd_d - qd) + (Kb / r) qd_d``; ``q_d`` is kept (the
    next warm start) and recorded in ``log.extra``."""
    n = q_d.shape[0]
    qd_d = inverse_apply(J_d, v_task, prm.law.exact, prm.law.damping)
    st.warm[0] = 1.0
    for i in range(n):
        st.q_d[i] = q_d[i]
        err = q_d[i] - x[i]
        st.integral[i] += err * prm.law.task.T
        log.extra[k, i] = q_d[i]
        log.v_cmd[k, i] = (
            prm.kp * err + prm.ki * st.integral[i] + prm.kd * (qd_d[i, 0] - x[n + i])
            + prm.kb_r[i] * qd_d[i, 0]
        )  # fmt: skip


register_tick(JointPIDKernelParams, joint_pid_tick)


@register("joint_pid", JointPIDParams)
class JointPIDController(TaskController):
    """Joint-space PID voltage control on the inverse kinematics of the path."""

    params: JointPIDParams
    extra = "q_d"

    def _has_tick(self) -> bool:
        return self.task.kind == "position"

    def _kernel(self) -> tuple[JointPIDKernelParams, JointPIDState]:
        p, robot, n = self.params, self.robot, self.robot.nv
        kb_r = np.asarray(self.motors.Kb, dtype=float) / np.asarray(self.motors.r, dtype=float)
        prm = JointPIDKernelParams(
            self._law(), float(p.kp), float(p.ki), float(p.kd), kb_r,
            np.array(robot.lower_limits, dtype=float), np.array(robot.upper_limits, dtype=float),
        )  # fmt: skip
        return prm, JointPIDState(self._task_state, np.zeros(1), np.zeros(n), np.zeros(n))

    def reset(self) -> None:
        """Forget the integral and the inverse-kinematics warm start."""
        super().reset()
        st = self._kernel_state
        st.warm[0] = 0.0
        st.q_d[:] = 0.0
        st.integral[:] = 0.0

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> None:  # fmt: skip
        st, n, damping = self._kernel_state, self.n, float(self.params.damping)
        start = st.q_d.copy() if st.warm[0] > 0.5 else x[:n].copy()
        q_d, _ = self.task.solve(x_d, start, tol=1e-12, max_iter=5, damping=damping)
        J_d = np.ascontiguousarray(self.task.kinematics(q_d)[2])
        v_task = v_d[self.task.rows] if self.task.kind == "position" else np.r_[v_d, 0, 0, 0]
        joint_pid_law(0, x, np.ascontiguousarray(q_d), J_d,
                      np.ascontiguousarray(v_task, dtype=float).reshape(-1, 1),
                      self._kernel_params, st, self._log1)  # fmt: skip
