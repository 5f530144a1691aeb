"""Baseline: model-based computed voltage.

Computed torque on the controller's nominal rigid-body and rotor model, mapped through its nominal
motor model to a voltage (exact when the model is exact):

    qdd_ref = J^+ (A_d + kd ed + kp e - Jdot qd) + P (k_null (q_p - q) - d_null qd)
    tau     = D(q) qdd_ref + C(q, qd) qd + G(q)                       (eq. 1)
    I_ref   = (J_m qdd_ref / r + B qd / r + r tau) / Km                (eqs. 2-3, 5)
    v       = R I_ref + L (I_ref - I_ref,prev) / T + Kb qd / r         (eq. 4)

(``A_d = edd + A`` as measured; ``I_ref,prev = I_ref`` at the first tick; ``P = I - J^+ J``, the
posture of a redundant arm in joint acceleration, off by default). The law's one
implementation is :func:`computed_voltage_reference` and :func:`computed_voltage_law`;
``Jdot qd`` and ``tau`` come from the kernels (:mod:`voltarm.kernels.dynamics`) in the compiled
tick :func:`computed_voltage_tick`, from Pinocchio otherwise. Position tasks only.

The law's model is its voltage scale (the full one, at every q, with the rest of the nominal
dynamics), so its gains are rates already. ``gains: auto`` (:func:`computed_voltage_rule`;
docs/gains.md, section 7.2): ``kd = 0.5 / (T/2 + L/R + d T)``, ``kp = kd^2/4``, a redundant
arm's posture at ``(kd/5)^2`` and ``2 kd/5``, backed off until the linearised loop decays. The
check models the law linearised at rest, with its memory of ``I_ref``
(:meth:`ComputedVoltageController.loop_law`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, PositiveFloat

from voltarm.actuators import MotorBank
from voltarm.analysis.law_loop import LawAt, LawModel, LinearLaw
from voltarm.analysis.loop_model import LoopGains, law_matrices
from voltarm.analysis.posture import IdealMode
from voltarm.control.base import ControllerParams, Resolved, register
from voltarm.control.common import (
    FloatArray,
    NullSpace,
    Posture,
    TaskController,
    TaskLog,
    TaskState,
    choose_inverse,
    measure_into,
    null_space_into,
    posture_state,
    reset_posture,
)
from voltarm.control.design.baseline import (
    Rule,
    RuleValue,
    apply_rule,
    configured,
    kd_why,
    null_rule,
    velocity_rate,
)
from voltarm.errors import ConfigError
from voltarm.kernels.dispatch import register_tick
from voltarm.kernels.dynamics import bias_acceleration, rnea
from voltarm.kernels.jit import inner
from voltarm.kernels.task import TaskLaw, inverse_apply
from voltarm.kernels.tree import Tree
from voltarm.robot import Robot, Task

if TYPE_CHECKING:
    from voltarm.control.base import ControllerSetting


class ComputedVoltageParams(ControllerParams):
    """Task-space gains [1/s^2, 1/s] (by default higher than the paper's: a model-based law
    can afford the bandwidth), the inverse's damping [m/rad] and a null-space posture.

    Attributes:
        gains: ``"manual"``: the gains as given; ``"auto"``: ``kp``, ``kd`` and, on a
            redundant arm, the null-space gains that the configuration does not set, from the
            nominal model and the sampling period (docs/gains.md, section 7.2).
        kp: Task position gain [1/s^2].
        kd: Task velocity gain [1/s].
        damping: lambda of the damped least-squares inverse [m/rad].
        null_space: Posture term for redundant arms, in joint acceleration:
            ``qdd_ref += (I - J^+ J) (gain (q_posture - q) - damping qd)`` (``gain`` [1/s^2],
            ``damping`` [1/s]).
    """

    gains: Literal["manual", "auto"] = "manual"
    kp: PositiveFloat = 2500.0
    kd: PositiveFloat = 100.0
    damping: float = Field(default=0.0, ge=0.0)
    null_space: NullSpace = NullSpace()

    def resolve(self, setting: ControllerSetting) -> Resolved:
        """``gains: auto`` by :func:`computed_voltage_rule`."""
        if self.gains != "auto":
            return Resolved(self)
        params, chosen, motion = apply_rule(self, setting, computed_voltage_rule(self, setting))
        return Resolved(params, chosen, motion)


def reference_gains(
    kp: float, kd: float, damping: float, m: int, n: int, k_null: float, d_null: float,
    delay: int,
) -> LoopGains:  # fmt: skip
    """The reference acceleration's numbers for the linear models (``Sigma = I``, ``Jh = J``)."""
    exact = choose_inverse("auto", m, n, damping) == "exact"
    return LoopGains(kp, kd, 0.0, 1.0, np.eye(n), exact, damping, k_null, d_null, delay)


def _gravity_jacobian(robot: Robot, q: FloatArray) -> FloatArray:
    """``dG/dq`` [N m/rad] by central differences."""
    n = q.shape[0]
    out = np.empty((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(q[j]))
        dq = np.zeros(n)
        dq[j] = h
        out[:, j] = (robot.gravity(q + dq) - robot.gravity(q - dq)) / (2.0 * h)
    return out


def linear_law(
    robot: Robot, motors: MotorBank, T: float, gains: LoopGains, q: FloatArray, Jt: FloatArray
) -> LinearLaw:
    """The law linearised at rest at q (the path frozen there): ``dqdd_ref = Pq dq_m + Pqd
    dqd_m``, ``dI_ref = Hq dq_m + Hqd dqd_m`` (the rigid body's ``D``, the rotors, the
    gravity's derivative), ``v = (R + L/T) dI_ref - (L/T) dI_prev + Kb/r dqd_m``; the memory
    is ``I_ref`` of the previous tick."""
    K, SP, _ = law_matrices(Jt, gains)
    KJ = K @ Jt
    Pq = -(gains.kp * KJ + gains.k_null * SP)
    Pqd = -(gains.kd * KJ + gains.d_null * SP)
    r = np.asarray(motors.r, dtype=float)
    km = np.asarray(motors.Km, dtype=float)
    inertia = np.diag(np.asarray(motors.J) / r) + r[:, None] * robot.mass_matrix(q)
    Hq = (inertia @ Pq + r[:, None] * _gravity_jacobian(robot, q)) / km[:, None]
    Hqd = (inertia @ Pqd + np.diag(np.asarray(motors.B) / r)) / km[:, None]
    H = np.hstack([Hq, Hqd])
    lead = np.asarray(motors.L, dtype=float) / T
    Cx = (np.asarray(motors.R) + lead)[:, None] * H
    Cx[:, q.shape[0] :] += np.diag(np.asarray(motors.Kb) / r)
    return LinearLaw(Cx, -np.diag(lead), np.zeros((q.shape[0], q.shape[0])), H)


def computed_voltage_rule(params: ComputedVoltageParams, setting: ControllerSetting) -> Rule:
    """The rule of ``gains: auto`` for the computed voltage (see the module docstring)."""

    robot, motors, task, T = setting.robot, setting.motors, setting.task, setting.sampling_period
    fixed = configured(params, ("kp", "kd", "null_space.gain", "null_space.damping"))
    kd = float(fixed.get("kd", velocity_rate(motors, T, setting.delay)))
    redundant = task.m < robot.nv
    values = (
        RuleValue("kd", kd, 1, kd_why(setting.delay), " 1/s"),
        RuleValue("kp", kd * kd / 4.0, 2, "kd^2/4", " 1/s^2"),
        *null_rule(kd, redundant),
    )

    def gains(v: dict[str, float]) -> LoopGains:
        return reference_gains(v["kp"], v["kd"], float(params.damping), task.m, robot.nv,
                               v.get("null_space.gain", 0.0), v.get("null_space.damping", 0.0),
                               setting.delay)  # fmt: skip

    def law_at(v: dict[str, float]) -> LawAt:
        g = gains(v)
        return lambda q, Jt: linear_law(robot, motors, T, g, q, Jt)

    def ideal(v: dict[str, float]) -> tuple[LoopGains, IdealMode]:
        return gains(v), "model"

    return Rule("computed_voltage", "the nominal model as the voltage scale", values, fixed,
                law_at, ideal if redundant else None)  # fmt: skip


class ComputedVoltageKernelParams(NamedTuple):
    """Gains ``kp, kd``, and the nominal motors per joint (n,) each: ``J / r``, ``B / r``,
    ``r``, ``Km``, ``R``, ``L``, ``Kb / r``; the null-space gain and damping (0: off)."""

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
    k_null: float
    d_null: float


class ComputedVoltageState(NamedTuple):
    """The task measurement's memory, ``warm[0]`` 1.0 once ``i_prev`` holds the previous
    current reference (n,), and the null-space posture's memory."""

    task: TaskState
    warm: np.ndarray
    i_prev: np.ndarray
    posture: Posture


@njit(cache=True, error_model="numpy")
def computed_voltage_reference(
    k: int, x: np.ndarray, J: np.ndarray, A: np.ndarray, bias: np.ndarray,
    prm: ComputedVoltageKernelParams, st: ComputedVoltageState, log: TaskLog,
) -> np.ndarray:  # fmt: skip  # pragma: no cover - compiled
    """``qdd_ref = J^+ (a_ref + kd ed + kp e - Jdot qd) + P (k_null (q_p - q) - d_null qd)``
    from row k's errors and the task point's bias acceleration ``Jdot qd`` (3,)."""
    m = A.shape[0]
    rows = prm.law.task.rows
    e, ed, edd = log.e[k], log.ed[k], log.edd[k]
    rhs = np.empty((m, 1))
    for i in range(m):
        rhs[i, 0] = (edd[i] + A[i]) + prm.kd * ed[i] + prm.kp * e[i] - bias[rows[i]]
    qdd = inverse_apply(J, rhs, prm.law.exact, prm.law.damping)[:, 0].copy()
    if prm.k_null > 0.0 or prm.d_null > 0.0:
        null_space_into(x, J, prm.k_null, prm.d_null, prm.law.damping, st.posture, qdd)
    return qdd


@njit(cache=True, error_model="numpy")
def computed_voltage_law(
    k: int, x: np.ndarray, qdd: np.ndarray, tau: np.ndarray, prm: ComputedVoltageKernelParams,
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


@inner
def computed_voltage_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: ComputedVoltageKernelParams, st: ComputedVoltageState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task measurement, ``Jdot qd`` and the inverse dynamics from the kernels, then
    :func:`computed_voltage_reference` and :func:`computed_voltage_law`."""
    J, A, _ = measure_into(k, x, X_d, V_d, A_d, tree, prm.law, st.task, log)
    n = tree.parent.shape[0]
    task = prm.law.task
    q = x[:n].copy()
    qd = x[n : 2 * n].copy()
    bias = bias_acceleration(q, qd, task.frame_joint, task.frame_pos, tree)
    qdd = computed_voltage_reference(k, x, J, A, bias, prm, st, log)
    computed_voltage_law(k, x, qdd, rnea(q, qd, qdd, tree), prm, st, log)


register_tick(ComputedVoltageKernelParams, computed_voltage_tick)


@register("computed_voltage", ComputedVoltageParams)
class ComputedVoltageController(TaskController):
    """Computed torque on the nominal model, through the nominal motor model to voltages."""

    params: ComputedVoltageParams

    def __init__(
        self, robot: Robot, motors: MotorBank, sampling_period: float,
        params: ComputedVoltageParams, task: Task | None = None, compiled: bool = True,
    ) -> None:  # fmt: skip
        self._posture = posture_state(robot.nv, params.null_space.posture)
        super().__init__(robot, motors, sampling_period, params, task, compiled)

    def _kernel(self) -> tuple[ComputedVoltageKernelParams, ComputedVoltageState]:
        if self.task.kind != "position":
            raise ConfigError("controller.type computed_voltage supports position tasks only")
        p, m, ns = self.params, self.motors, self.params.null_space
        r = np.asarray(m.r, dtype=float)

        def arr(a: Any) -> FloatArray:
            return np.array(a, dtype=float)

        prm = ComputedVoltageKernelParams(
            self._law(), float(p.kp), float(p.kd), arr(np.asarray(m.J) / r),
            arr(np.asarray(m.B) / r), arr(r), arr(m.Km), arr(m.R), arr(m.L),
            arr(np.asarray(m.Kb) / r), float(ns.gain), float(ns.damping),
        )  # fmt: skip
        state = ComputedVoltageState(self._task_state, np.zeros(1), np.zeros(self.n),
                                     self._posture)  # fmt: skip
        return prm, state

    def reset(self) -> None:
        """Forget the previous task velocity, current reference and posture."""
        super().reset()
        self._kernel_state.warm[0] = 0.0
        self._kernel_state.i_prev[:] = 0.0
        reset_posture(self._posture, self.params.null_space.posture)

    def loop_law(self, delay: int = 0) -> LawModel:
        """The law as the check models it: linearised at rest, with its memory of ``I_ref``."""
        p, ns = self.params, self.params.null_space
        gains = reference_gains(float(p.kp), float(p.kd), float(p.damping), self.m, self.n,
                                float(ns.gain), float(ns.damping), delay)  # fmt: skip
        robot, motors, T = self.robot, self.motors, self.T
        return LawModel(
            "computed_voltage", lambda q, Jt: linear_law(robot, motors, T, gains, q, Jt),
            float(p.kd), delay, True, gains, "model",
            "computed voltage linearised at rest: the nominal inertia, rotors, gravity's "
            "derivative and armature (L dI_ref/dt with its previous I_ref)",
        )  # fmt: skip

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> None:  # fmt: skip
        robot, n, prm, st = self.robot, self.n, self._kernel_params, self._kernel_state
        q, qd = x[:n].copy(), x[n:].copy()
        bias = robot.task_bias_acceleration(q, qd)
        qdd = computed_voltage_reference(0, x, J, A, bias, prm, st, self._log1)
        tau = robot.mass_matrix(q) @ qdd + robot.coriolis(q, qd) + robot.gravity(q)
        computed_voltage_law(0, x, qdd, tau, prm, st, self._log1)
