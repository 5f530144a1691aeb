"""Baseline: joint-space PID voltage control on the inverse kinematics of the path.

At every tick the desired joint positions ``q_d`` follow the desired task point by damped Newton
steps started from the previous tick's solution (5 steps at most, tolerance 1e-12, within the
joint limits), ``qd_d = J(q_d)^+ V_d``, and

    v = Sigma (kp (q_d - q) + ki integral(q_d - q) dt + kd (qd_d - qd)) + (Kb / r) qd_d

(the last term, from the nominal motors, feeds the back-EMF of the desired speed forward; the
integral is the sum of ``(q_d - q) T``; ``Sigma`` is the voltage scale, the identity by
default: the gains in volts).

``gains: auto`` (:func:`joint_pid_rule`; docs/gains.md, section 7.4): ``Sigma`` from the nominal
model at q0 (the gains then rates of the joint error), the velocity loop's
``kd = 0.5 / (T/2 + L/R + d T)``, and a triple pole at ``kd/3``: ``kp = kd^2/3``,
``ki = kd^3/27`` (``(s + kd/3)^3``), backed off until the linearised loop decays. The check
models the law linearised at rest with its integral (:meth:`JointPIDController.loop_law`);
the inverse kinematics is the path's, frozen there.

The law's one implementation is :func:`joint_pid_law`; on position tasks the compiled tick
:func:`joint_pid_tick` also solves the inverse kinematics, on pose tasks
:meth:`voltarm.robot.Task.solve` does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, PositiveFloat

from voltarm.actuators import MotorBank
from voltarm.analysis.law_loop import LawAt, LawModel, LinearLaw
from voltarm.control.base import ControllerParams, Resolved, register
from voltarm.control.common import (
    FloatArray,
    TaskController,
    TaskLog,
    TaskState,
    VoltageScale,
    measure_into,
    scale_into,
    scale_matrix,
)
from voltarm.control.design.baseline import (
    Rule,
    RuleValue,
    apply_rule,
    configured,
    kd_why,
    manual_scale,
    scale_head,
    velocity_rate,
)
from voltarm.control.design.voltage_scale import voltage_scale_matrix
from voltarm.kernels.dispatch import register_tick
from voltarm.kernels.jit import inner
from voltarm.kernels.rigid_body import frame_kinematics
from voltarm.kernels.task import TaskKernel, TaskLaw, damped_apply, inverse_apply
from voltarm.kernels.tree import Tree
from voltarm.robot import Robot, Task

if TYPE_CHECKING:
    from voltarm.control.base import ControllerSetting


class JointPIDParams(ControllerParams):
    """Joint gains [V/rad, V/(rad s), V s/rad with the voltage scale 1], the voltage scale and
    the inverse's damping [m/rad].

    Attributes:
        gains: ``"manual"``: the gains as given; ``"auto"``: ``kp``, ``ki``, ``kd`` and the
            voltage scale that the configuration does not set, from the nominal model and the
            sampling period (docs/gains.md, section 7.4).
        voltage_scale: ``Sigma`` [V s^2/rad, or V s^2/m for a prismatic joint]: a number, a
            list (a diagonal), an n x n matrix, or ``"model"`` (as the paper's controller's);
            1: the gains are in volts.
        kp: Proportional gain [V/rad with the voltage scale 1; 1/s^2 times it in general].
        ki: Integral gain [V/(rad s) with the voltage scale 1; 1/s^3 times it].
        kd: Derivative gain [V s/rad with the voltage scale 1; 1/s times it].
        damping: lambda of the inverse kinematics' damped least squares [m/rad].
    """

    gains: Literal["manual", "auto"] = "manual"
    voltage_scale: VoltageScale = 1.0
    kp: PositiveFloat = 2000.0
    ki: float = Field(default=20000.0, ge=0.0)
    kd: float = Field(default=20.0, ge=0.0)
    damping: float = Field(default=1e-4, ge=0.0)

    def resolve(self, setting: ControllerSetting) -> Resolved:
        """``gains: auto`` by :func:`joint_pid_rule`, ``voltage_scale: model`` at q0."""
        if self.gains != "auto":
            return Resolved(manual_scale(self, setting))
        params, chosen, motion = apply_rule(self, setting, joint_pid_rule(self, setting))
        return Resolved(params, chosen, motion)


def linear_law(kp: float, ki: float, kd: float, sigma: FloatArray, T: float) -> LinearLaw:
    """The law linearised at rest with the path (and so ``q_d``) frozen: ``v = Sigma (-(kp +
    ki T) dq_m + ki c - kd dqd_m)``, its integral ``c+ = c - T dq_m``."""
    n = sigma.shape[0]
    eye, zero = np.eye(n), np.zeros((n, n))
    Cx = sigma @ np.hstack([-(kp + ki * T) * eye, -kd * eye])
    return LinearLaw(Cx, ki * sigma, eye, np.hstack([-T * eye, zero]))


def joint_pid_rule(params: JointPIDParams, setting: ControllerSetting) -> Rule:
    """The rule of ``gains: auto`` for the joint PID (see the module docstring)."""

    robot, motors, T = setting.robot, setting.motors, setting.sampling_period
    fixed = configured(params, ("kp", "ki", "kd", "voltage_scale"))
    sigma = voltage_scale_matrix(fixed.get("voltage_scale", "model"), robot, motors, setting.q0)
    kd = float(fixed.get("kd", velocity_rate(motors, T, setting.delay)))
    values = (
        RuleValue("kd", kd, 1, kd_why(setting.delay), " 1/s"),
        RuleValue("kp", kd * kd / 3.0, 2, "kd^2/3", " 1/s^2"),
        RuleValue("ki", kd**3 / 27.0, 3, "kd^3/27: a triple pole at kd/3", " 1/s^3"),
    )

    def law_at(v: dict[str, float]) -> LawAt:
        law = linear_law(v["kp"], v["ki"], v["kd"], sigma, T)
        return lambda q, Jt: law

    return Rule("joint_pid", scale_head(fixed), values, fixed, law_at, None, sigma)


class JointPIDKernelParams(NamedTuple):
    """Joint gains ``kp, ki, kd``, the back-EMF feed-forward ``Kb / r`` (n,), joint limits of the
    inverse kinematics (n,) each, the task/inverse of the law (its damping is the IK's), and the
    voltage scale (n, n) (``unit``: the identity)."""

    law: TaskLaw
    kp: float
    ki: float
    kd: float
    kb_r: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    vscale: np.ndarray
    unit: bool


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
    ``v = Sigma (kp (q_d - q) + ki integral + kd (qd_d - qd)) + (Kb / r) qd_d``; ``q_d`` is
    kept (the next warm start) and recorded in ``log.extra``."""
    n = q_d.shape[0]
    qd_d = inverse_apply(J_d, v_task, prm.law.exact, prm.law.damping)
    st.warm[0] = 1.0
    u = np.empty(n)
    for i in range(n):
        st.q_d[i] = q_d[i]
        err = q_d[i] - x[i]
        st.integral[i] += err * prm.law.task.T
        log.extra[k, i] = q_d[i]
        u[i] = prm.kp * err + prm.ki * st.integral[i] + prm.kd * (qd_d[i, 0] - x[n + i])
    scale_into(prm.vscale, prm.unit, u, log.v_cmd, k)
    for i in range(n):
        log.v_cmd[k, i] = log.v_cmd[k, i] + prm.kb_r[i] * qd_d[i, 0]


register_tick(JointPIDKernelParams, joint_pid_tick)


@register("joint_pid", JointPIDParams)
class JointPIDController(TaskController):
    """Joint-space PID voltage control on the inverse kinematics of the path."""

    params: JointPIDParams
    extra = "q_d"

    def __init__(
        self, robot: Robot, motors: MotorBank, sampling_period: float, params: JointPIDParams,
        task: Task | None = None, compiled: bool = True,
    ) -> None:  # fmt: skip
        #: ``Sigma`` as an n x n matrix (``model`` at the neutral configuration; an experiment
        #: resolves it at the initial configuration before).
        self.voltage_scale = scale_matrix(params.voltage_scale, robot, motors, robot.neutral())
        super().__init__(robot, motors, sampling_period, params, task, compiled)

    def _has_tick(self) -> bool:
        return self.task.kind == "position"

    def _kernel(self) -> tuple[JointPIDKernelParams, JointPIDState]:
        p, robot, n = self.params, self.robot, self.robot.nv
        kb_r = np.asarray(self.motors.Kb, dtype=float) / np.asarray(self.motors.r, dtype=float)
        unit = bool(np.array_equal(self.voltage_scale, np.eye(n)))
        prm = JointPIDKernelParams(
            self._law(), float(p.kp), float(p.ki), float(p.kd), kb_r,
            np.array(robot.lower_limits, dtype=float), np.array(robot.upper_limits, dtype=float),
            self.voltage_scale.copy(), unit,
        )  # fmt: skip
        return prm, JointPIDState(self._task_state, np.zeros(1), np.zeros(n), np.zeros(n))

    def reset(self) -> None:
        """Forget the integral and the inverse-kinematics warm start."""
        super().reset()
        st = self._kernel_state
        st.warm[0] = 0.0
        st.q_d[:] = 0.0
        st.integral[:] = 0.0

    def loop_law(self, delay: int = 0) -> LawModel:
        """The law as the check models it: linearised at rest with its integral, the path's
        inverse kinematics frozen."""
        p = self.params
        law = linear_law(float(p.kp), float(p.ki), float(p.kd), self.voltage_scale, self.T)
        return LawModel(
            "joint_pid", lambda q, Jt: law, float(p.kd), delay, False, None, "feedback",
            "joint PID linearised at rest with its integral (the inverse kinematics frozen)",
            ("the inverse kinematics' clamping at the joint limits and the integral's wind-up "
             "in saturation",),
        )  # fmt: skip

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
