"""The control laws, written once (numba): the task measurement every task-space law shares, and
the baselines' ticks.

Each law is a tick ``tick(k, x, X_d, V_d, A_d, tree, params, state, log)`` that reads the
measured ``x = [q, qd, ...]`` and row k of the desired path, updates its state in place and writes
row k of its record (``v_cmd``, the standard telemetry ``X, e, ed, edd, sigma_min`` and its own).
The controller's Python :meth:`~voltarm.control.Controller.step` calls the same tick at row 0 of a
one-row record (:func:`tick_once`), and the compiled loop (:mod:`voltarm.kernels.loop`) at every
row; :func:`controller_tick` picks the tick from the type of ``params``.

- :func:`measure_task`: ``X = fk(q)``, the task Jacobian (the selected linear rows, or all six
  rows of a pose task), ``V = J qd``, ``A_k = (V_k - V_{k-1}) / T`` (``A_0 = 0``) and the errors
  ``e, ed, edd`` (:mod:`voltarm.robot.task`; the orientation error of a pose task is
  ``log3(R_d R^T)`` with :func:`log3` as Pinocchio's, its desired rates zero).
- :func:`task_pd_tick`: ``v = Jh^-1 (a_ref + kd ed + kp e)`` with ``a_ref = edd + A``
  (:mod:`voltarm.control.task_pd`).
- :func:`sliding_mode_tick`: ``v = Jh^-1 (a_ref + lam ed) + K sat(Jh^-1 (ed + lam e) / phi)``
  (:mod:`voltarm.control.sliding_mode`).
- :func:`joint_pid_tick`: damped Newton inverse kinematics of ``X_d`` warm-started at the previous
  solution, ``qd_d = J(q_d)^+ V_d`` and the joint PID with the back-EMF feed-forward
  (:mod:`voltarm.control.joint_pid`; position tasks).
- :func:`computed_voltage_tick`: computed torque on the nominal model
  (:func:`voltarm.kernels.dynamics.rnea`, ``Jdot qd`` from
  :func:`voltarm.kernels.dynamics.bias_acceleration`) through the nominal motor model to
  voltages (:mod:`voltarm.control.computed_voltage`; position tasks).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from voltarm.kernels.dynamics import bias_acceleration, rnea
from voltarm.kernels.fuzzy import (
    FuzzyParams,
    TaskKernel,
    _damped_apply,
    _inverse_apply,
    fuzzy_tick,
    measure_task,
    smallest_singular_value,
)
from voltarm.kernels.rigid_body import Tree, frame_kinematics

__all__ = [
    "ComputedVoltageParams",
    "ComputedVoltageState",
    "JointPIDParams",
    "JointPIDState",
    "SlidingModeParams",
    "TaskLaw",
    "TaskLog",
    "TaskPDParams",
    "TaskState",
    "controller_tick",
    "measure_task",
    "tick_once",
]


class TaskState(NamedTuple):
    """The task measurement's memory: ``flags[0]`` 1.0 while the first tick is pending, the
    previous task velocity ``v_prev`` (m,)."""

    flags: np.ndarray
    v_prev: np.ndarray


class TaskLog(NamedTuple):
    """A baseline's record (N rows): ``v_cmd`` (N, n), ``X`` (N, 3), ``e, ed, edd`` (N, m),
    ``sigma_min`` (N,), and the law's own signal ``extra`` (N, n): ``s`` of the sliding mode,
    ``q_d`` of the joint PID (unused, (N, 0), by task PD)."""

    v_cmd: np.ndarray
    X: np.ndarray
    e: np.ndarray
    ed: np.ndarray
    edd: np.ndarray
    sigma_min: np.ndarray
    extra: np.ndarray


class TaskLaw(NamedTuple):
    """The task and the Jacobian inverse of a task-space baseline.

    Attributes:
        task: The task (:class:`voltarm.kernels.fuzzy.TaskKernel`).
        scale: ``jacobian_scale`` (``Jh = scale J``).
        exact: Exact inverse of a square Jh (else damped least squares).
        damping: lambda of the damped least-squares inverse.
    """

    task: TaskKernel
    scale: float
    exact: bool
    damping: float


class TaskPDParams(NamedTuple):
    """``kp`` [1/s^2], ``kd`` [1/s] and the task/inverse of the law."""

    law: TaskLaw
    kp: float
    kd: float


class SlidingModeParams(NamedTuple):
    """Surface slope ``lam`` [1/s], bound ``K`` [V], boundary layer ``phi`` (0: sign)."""

    law: TaskLaw
    lam: float
    bound: float
    boundary: float


class JointPIDParams(NamedTuple):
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


class ComputedVoltageParams(NamedTuple):
    """Gains ``kp, kd``, and the nominal motors per joint (n,) each: ``J / r``, ``B / r``,
    ``r``, ``Km``, ``R``, ``L``, ``Kb / r``."""

    law: TaskLaw
    kp: float
    kd: float
    j_r: np.ndarray
    b_r: np.ndarray
    r: np.ndarray
    km: np.ndarray
    res: np.ndarray
    ind: np.ndarray
    kb_r: np.ndarray


class ComputedVoltageState(NamedTuple):
    """The task measurement's memory, ``warm[0]`` 1.0 once ``i_prev`` holds the previous
    current reference (n,)."""

    task: TaskState
    warm: np.ndarray
    i_prev: np.ndarray


@njit(cache=True, error_model="numpy")
def _measure(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    law: TaskLaw, st: TaskState, log: TaskLog,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip  # pragma: no cover - compiled
    """The shared part of a baseline's tick: the task measurement into row k of ``log``.

    Returns ``(J, A, X)``: the task Jacobian (m, n), the measured task acceleration (m,) and
    the tool position."""
    n = tree.parent.shape[0]
    m = log.e.shape[1]
    J = np.empty((m, n))
    A = np.empty(m)
    first = st.flags[0] > 0.5
    pf = measure_task(k, x, X_d, V_d, A_d, tree, law.task, st.v_prev, first, J, log.e[k],
                      log.ed[k], log.edd[k], A)  # fmt: skip
    st.flags[0] = 0.0
    for a in range(3):
        log.X[k, a] = pf[a]
    log.sigma_min[k] = smallest_singular_value(J)
    return J, A, pf


@njit(cache=True, error_model="numpy")
def _scaled(J: np.ndarray, scale: float) -> np.ndarray:  # pragma: no cover - compiled
    Jh = np.empty_like(J)
    for i in range(J.shape[0]):
        for c in range(J.shape[1]):
            Jh[i, c] = scale * J[i, c]
    return Jh


@njit(cache=True, error_model="numpy")
def task_pd_law(
    k: int, J: np.ndarray, A: np.ndarray, prm: TaskPDParams, log: TaskLog
) -> None:  # pragma: no cover - compiled
    """``v = Jh^-1 (a_ref + kd ed + kp e)``, ``a_ref = edd + A``, from row k's errors."""
    m = A.shape[0]
    e, ed, edd = log.e[k], log.ed[k], log.edd[k]
    rhs = np.empty((m, 1))
    for i in range(m):
        rhs[i, 0] = (edd[i] + A[i]) + prm.kd * ed[i] + prm.kp * e[i]
    sol = _inverse_apply(_scaled(J, prm.law.scale), rhs, prm.law.exact, prm.law.damping)
    for i in range(sol.shape[0]):
        log.v_cmd[k, i] = sol[i, 0]


@njit(cache=True, error_model="numpy")
def task_pd_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: TaskPDParams, st: TaskState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task measurement, then :func:`task_pd_law`."""
    J, A, _ = _measure(k, x, X_d, V_d, A_d, tree, prm.law, st, log)
    task_pd_law(k, J, A, prm, log)


@njit(cache=True, error_model="numpy")
def sliding_mode_law(
    k: int, J: np.ndarray, A: np.ndarray, prm: SlidingModeParams, log: TaskLog
) -> None:  # pragma: no cover - compiled
    """``s = Jh^-1 (ed + lam e)``, ``v = Jh^-1 (a_ref + lam ed) + K sat(s / phi)`` (``sign``
    for phi = 0), from row k's errors; s goes to ``log.extra``."""
    m = A.shape[0]
    e, ed, edd = log.e[k], log.ed[k], log.edd[k]
    rhs = np.empty((m, 2))
    for i in range(m):
        rhs[i, 0] = (edd[i] + A[i]) + prm.lam * ed[i]
        rhs[i, 1] = ed[i] + prm.lam * e[i]
    sol = _inverse_apply(_scaled(J, prm.law.scale), rhs, prm.law.exact, prm.law.damping)
    for i in range(sol.shape[0]):
        s = sol[i, 1]
        log.extra[k, i] = s
        sw = np.sign(s) if prm.boundary == 0.0 else min(max(s / prm.boundary, -1.0), 1.0)
        log.v_cmd[k, i] = sol[i, 0] + prm.bound * sw


@njit(cache=True, error_model="numpy")
def sliding_mode_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: SlidingModeParams, st: TaskState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task measurement, then :func:`sliding_mode_law`."""
    J, A, _ = _measure(k, x, X_d, V_d, A_d, tree, prm.law, st, log)
    sliding_mode_law(k, J, A, prm, log)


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


@njit(cache=True, error_model="numpy")
def joint_pid_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: JointPIDParams, st: JointPIDState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """Inverse kinematics of ``X_d`` (5 damped Newton steps within the limits, tolerance
    1e-12, from the previous solution), ``qd_d = J(q_d)^+ V_d``, then
    ``v = kp (q_d - q) + ki integral + kd (qd_d - qd) + (Kb / r) qd_d``."""
    _measure(k, x, X_d, V_d, A_d, tree, prm.law, st.task, log)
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
        step = _damped_apply(J, res, lam)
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
    prm: JointPIDParams, st: JointPIDState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """From the inverse kinematics' ``q_d``, the task Jacobian there and the desired task
    velocity ``v_task`` (m, 1): ``qd_d = J_d^+ v_task`` and
    ``v = kp (q_d - q) + ki integral + kd (qd_d - qd) + (Kb / r) qd_d``; ``q_d`` is kept (the
    next warm start) and recorded in ``log.extra``."""
    n = q_d.shape[0]
    m = J_d.shape[0]
    lam = prm.law.damping
    qd_d = _inverse_apply(J_d, v_task, m == n and lam == 0.0, lam)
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


@njit(cache=True, error_model="numpy")
def computed_voltage_reference(
    k: int, J: np.ndarray, A: np.ndarray, bias: np.ndarray, prm: ComputedVoltageParams,
    log: TaskLog,
) -> np.ndarray:  # fmt: skip  # pragma: no cover - compiled
    """``qdd_ref = J^+ (a_ref + kd ed + kp e - Jdot qd)`` from row k's errors and the task
    point's bias acceleration ``Jdot qd`` (3,)."""
    m = A.shape[0]
    rows = prm.law.task.rows
    e, ed, edd = log.e[k], log.ed[k], log.edd[k]
    rhs = np.empty((m, 1))
    for i in range(m):
        rhs[i, 0] = (edd[i] + A[i]) + prm.kd * ed[i] + prm.kp * e[i] - bias[rows[i]]
    return _inverse_apply(J, rhs, prm.law.exact, prm.law.damping)[:, 0].copy()


@njit(cache=True, error_model="numpy")
def computed_voltage_law(
    k: int, x: np.ndarray, qdd: np.ndarray, tau: np.ndarray, prm: ComputedVoltageParams,
    st: ComputedVoltageState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """From ``qdd_ref`` and ``tau = D qdd_ref + C qd + G`` of the nominal model:
    ``I_ref = (J/r qdd_ref + B/r qd + r tau) / Km``, ``v = R I_ref + L dI_ref/dt + Kb/r qd``
    (``dI_ref/dt = 0`` at the first tick)."""
    n = qdd.shape[0]
    warm = st.warm[0] > 0.5
    for i in range(n):
        w = x[n + i]
        current = (prm.j_r[i] * qdd[i] + prm.b_r[i] * w + prm.r[i] * tau[i]) / prm.km[i]
        di = (current - st.i_prev[i]) / prm.law.task.T if warm else 0.0
        st.i_prev[i] = current
        log.v_cmd[k, i] = prm.res[i] * current + prm.ind[i] * di + prm.kb_r[i] * w
    st.warm[0] = 1.0


@njit(cache=True, error_model="numpy")
def computed_voltage_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: ComputedVoltageParams, st: ComputedVoltageState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task measurement, ``Jdot qd`` and the inverse dynamics from the kernels, then
    :func:`computed_voltage_reference` and :func:`computed_voltage_law`."""
    J, A, _ = _measure(k, x, X_d, V_d, A_d, tree, prm.law, st.task, log)
    n = tree.parent.shape[0]
    task = prm.law.task
    q = x[:n].copy()
    qd = x[n : 2 * n].copy()
    bias = bias_acceleration(q, qd, task.frame_joint, task.frame_pos, tree)
    qdd = computed_voltage_reference(k, J, A, bias, prm, log)
    computed_voltage_law(k, x, qdd, rnea(q, qd, qdd, tree), prm, st, log)


def controller_tick(k, x, X_d, V_d, A_d, tree, params, state, log):  # type: ignore[no-untyped-def]
    """The tick of the law whose parameters ``params`` are (compiled code only)."""
    raise NotImplementedError("controller_tick is called from compiled code")


@overload(controller_tick, jit_options={"cache": True, "error_model": "numpy"})  # type: ignore[typeddict-unknown-key]
def _controller_tick(k, x, X_d, V_d, A_d, tree, params, state, log):  # type: ignore[no-untyped-def]
    cls = getattr(params, "instance_class", None)
    if cls is FuzzyParams:
        return lambda k, x, X_d, V_d, A_d, tree, params, state, log: fuzzy_tick(
            k, x, X_d, V_d, A_d, tree, params, state, log
        )
    if cls is TaskPDParams:
        return lambda k, x, X_d, V_d, A_d, tree, params, state, log: task_pd_tick(
            k, x, X_d, V_d, A_d, tree, params, state, log
        )
    if cls is SlidingModeParams:
        return lambda k, x, X_d, V_d, A_d, tree, params, state, log: sliding_mode_tick(
            k, x, X_d, V_d, A_d, tree, params, state, log
        )
    if cls is JointPIDParams:
        return lambda k, x, X_d, V_d, A_d, tree, params, state, log: joint_pid_tick(
            k, x, X_d, V_d, A_d, tree, params, state, log
        )
    if cls is ComputedVoltageParams:
        return lambda k, x, X_d, V_d, A_d, tree, params, state, log: computed_voltage_tick(
            k, x, X_d, V_d, A_d, tree, params, state, log
        )
    return None


@njit(cache=True, error_model="numpy")
def tick_once(
    x: np.ndarray, path: np.ndarray, tree: Tree, params: tuple, state: tuple, log: tuple
) -> None:  # pragma: no cover - compiled
    """One tick at row 0 for a call from Python; ``path`` stacks ``X_d, V_d, A_d`` as
    (3, 1, 3)."""
    controller_tick(0, x, path[0], path[1], path[2], tree, params, state, log)
