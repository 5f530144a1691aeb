"""Baseline: the paper's task-space voltage law without the estimator (eq. 16 with f = 0),

    v = Sigma Jh^+ (A_d + kd ed + kp e) + Sigma (I - Jh^+ Jh) (k_null (q_p - q) - d_null qd)

with ``A_d = edd + A`` as measured (``A`` the backward-difference task acceleration, 0 at the
first tick), ``Sigma`` the voltage scale (the identity by default: the law as eq. 16 writes it)
and a null-space posture for a redundant arm (off by default).

The law's one implementation is :func:`task_pd_law` (position and pose tasks); the compiled tick
:func:`task_pd_tick` measures the task first, and both loops call it.

``gains: auto`` (:func:`task_pd_rule`; docs/gains.md, section 7.1) is the paper's controller's
rule without the estimator's parts: ``Sigma`` from the nominal model at q0,
``kd = 0.5 / (T/2 + L/R + d T)``, ``kp = kd^2/4`` (critical damping of
``edd + kd ed + kp e = 0``), a redundant arm's posture at ``(kd/5)^2`` and ``2 kd/5``, backed
off until the linearised loop decays (:mod:`voltarm.control.design.baseline`). The check models
the law exactly at rest (:meth:`TaskPDController.loop_law`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, PositiveFloat

from voltarm.actuators import MotorBank
from voltarm.analysis.law_loop import LawAt, LawModel, task_feedback
from voltarm.analysis.loop_model import LoopGains
from voltarm.analysis.posture import IdealMode
from voltarm.control.base import ControllerParams, Resolved, register
from voltarm.control.common import (
    FloatArray,
    NullSpace,
    Posture,
    TaskController,
    TaskLog,
    TaskState,
    VoltageScale,
    choose_inverse,
    measure_into,
    null_space_into,
    posture_state,
    reset_posture,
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
    null_rule,
    scale_head,
    velocity_rate,
)
from voltarm.control.design.voltage_scale import voltage_scale_matrix
from voltarm.kernels.dispatch import register_tick
from voltarm.kernels.jit import inner
from voltarm.kernels.task import TaskLaw, inverse_apply, scaled
from voltarm.kernels.tree import Tree
from voltarm.robot import Robot, Task

if TYPE_CHECKING:
    from voltarm.control.base import ControllerSetting


class TaskPDParams(ControllerParams):
    """Gains [1/s^2, 1/s], the voltage scale, the controller's Jacobian scale, the inverse's
    damping [m/rad] and a null-space posture.

    Attributes:
        gains: ``"manual"``: the gains as given; ``"auto"``: ``kp``, ``kd``, the voltage scale
            and, on a redundant arm, the null-space gains that the configuration does not set,
            from the nominal model and the sampling period (docs/gains.md, section 7.1).
        voltage_scale: ``Sigma`` [V s^2/rad, or V s^2/m for a prismatic joint]: a number, a
            list (a diagonal), an n x n matrix, or ``"model"`` (as the paper's controller's);
            1 is the law as eq. 16 writes it.
        kp: Task position gain [1/s^2].
        kd: Task velocity gain [1/s].
        jacobian_scale: The controller uses ``Jh = jacobian_scale * J``.
        damping: lambda of the damped least-squares inverse [m/rad].
        null_space: Posture term for redundant arms (as the paper's controller's).
    """

    gains: Literal["manual", "auto"] = "manual"
    voltage_scale: VoltageScale = 1.0
    kp: PositiveFloat = 388.0
    kd: PositiveFloat = 108.0
    jacobian_scale: PositiveFloat = 1.0
    damping: float = Field(default=0.0, ge=0.0)
    null_space: NullSpace = NullSpace()

    def resolve(self, setting: ControllerSetting) -> Resolved:
        """``gains: auto`` by :func:`task_pd_rule`, ``voltage_scale: model`` at q0."""
        if self.gains != "auto":
            return Resolved(manual_scale(self, setting))
        params, chosen, motion = apply_rule(self, setting, task_pd_rule(self, setting))
        return Resolved(params, chosen, motion)


def task_pd_gains(
    kp: float, kd: float, params: TaskPDParams, sigma: FloatArray, m: int, n: int,
    k_null: float, d_null: float, delay: int,
) -> LoopGains:  # fmt: skip
    """The law's numbers for the linear models (the paper's law with ``alpha = 0``)."""
    damping = float(params.damping)
    exact = choose_inverse("auto", m, n, damping) == "exact"
    return LoopGains(kp, kd, 0.0, float(params.jacobian_scale), np.asarray(sigma, dtype=float),
                     exact, damping, k_null, d_null, delay)  # fmt: skip


def task_pd_rule(params: TaskPDParams, setting: ControllerSetting) -> Rule:
    """The rule of ``gains: auto`` for task PD (see the module docstring)."""

    robot, motors, task = setting.robot, setting.motors, setting.task
    keys = ("kp", "kd", "voltage_scale", "null_space.gain", "null_space.damping")
    fixed = configured(params, keys)
    sigma = voltage_scale_matrix(fixed.get("voltage_scale", "model"), robot, motors, setting.q0)
    kd = float(fixed.get("kd", velocity_rate(motors, setting.sampling_period, setting.delay)))
    redundant = task.m < robot.nv
    values = (
        RuleValue("kd", kd, 1, kd_why(setting.delay), " 1/s"),
        RuleValue("kp", kd * kd / 4.0, 2, "kd^2/4", " 1/s^2"),
        *null_rule(kd, redundant),
    )

    def gains(v: dict[str, float]) -> LoopGains:
        return task_pd_gains(v["kp"], v["kd"], params, sigma, task.m, robot.nv,
                             v.get("null_space.gain", 0.0), v.get("null_space.damping", 0.0),
                             setting.delay)  # fmt: skip

    def law_at(v: dict[str, float]) -> LawAt:
        g = gains(v)
        return lambda q, Jt: task_feedback(Jt, g)

    def ideal(v: dict[str, float]) -> tuple[LoopGains, IdealMode]:
        return gains(v), "feedback"

    return Rule(
        "task_pd", scale_head(fixed), values, fixed, law_at, ideal if redundant else None, sigma
    )


class TaskPDKernelParams(NamedTuple):
    """``kp`` [1/s^2], ``kd`` [1/s], the task/inverse of the law, the voltage scale (n, n)
    (``unit``: the identity), the null-space gain and damping (0: off)."""

    law: TaskLaw
    kp: float
    kd: float
    vscale: np.ndarray
    unit: bool
    k_null: float
    d_null: float


class TaskPDState(NamedTuple):
    """The task measurement's memory and the null-space posture's."""

    task: TaskState
    posture: Posture


@njit(cache=True, error_model="numpy")
def task_pd_law(
    k: int, x: np.ndarray, J: np.ndarray, A: np.ndarray, prm: TaskPDKernelParams,
    st: TaskPDState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """``v = Sigma (Jh^+ (a_ref + kd ed + kp e) + P (k_null (q_p - q) - d_null qd))``,
    ``a_ref = edd + A``, from row k's errors at the measured ``x = [q, qd]``."""
    m = A.shape[0]
    e, ed, edd = log.e[k], log.ed[k], log.edd[k]
    rhs = np.empty((m, 1))
    for i in range(m):
        rhs[i, 0] = (edd[i] + A[i]) + prm.kd * ed[i] + prm.kp * e[i]
    Jh = scaled(J, prm.law.scale)
    sol = inverse_apply(Jh, rhs, prm.law.exact, prm.law.damping)
    n = sol.shape[0]
    u = np.empty(n)
    for i in range(n):
        u[i] = sol[i, 0]
    if prm.k_null > 0.0 or prm.d_null > 0.0:
        null_space_into(x, Jh, prm.k_null, prm.d_null, prm.law.damping, st.posture, u)
    scale_into(prm.vscale, prm.unit, u, log.v_cmd, k)


@inner
def task_pd_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: TaskPDKernelParams, st: TaskPDState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task measurement, then :func:`task_pd_law`."""
    J, A, _ = measure_into(k, x, X_d, V_d, A_d, tree, prm.law, st.task, log)
    task_pd_law(k, x, J, A, prm, st, log)


register_tick(TaskPDKernelParams, task_pd_tick)


@register("task_pd", TaskPDParams)
class TaskPDController(TaskController):
    """Task-space PD voltage law (the paper's law without its fuzzy estimator)."""

    params: TaskPDParams

    def __init__(
        self, robot: Robot, motors: MotorBank, sampling_period: float, params: TaskPDParams,
        task: Task | None = None, compiled: bool = True,
    ) -> None:  # fmt: skip
        posture = params.null_space.posture
        q_ref = robot.neutral() if posture is None else np.asarray(posture, dtype=float)
        #: ``Sigma`` as an n x n matrix (``model`` at the posture, else at the neutral
        #: configuration; an experiment resolves it at the initial configuration before).
        self.voltage_scale = scale_matrix(params.voltage_scale, robot, motors, q_ref)
        self._posture = posture_state(robot.nv, posture)
        super().__init__(robot, motors, sampling_period, params, task, compiled)

    def _kernel(self) -> tuple[TaskPDKernelParams, TaskPDState]:
        p, ns = self.params, self.params.null_space
        unit = bool(np.array_equal(self.voltage_scale, np.eye(self.n)))
        prm = TaskPDKernelParams(self._law(), float(p.kp), float(p.kd), self.voltage_scale.copy(),
                                 unit, float(ns.gain), float(ns.damping))  # fmt: skip
        return prm, TaskPDState(self._task_state, self._posture)

    def reset(self) -> None:
        """Forget the previous task velocity and the posture taken at the first tick."""
        super().reset()
        reset_posture(self._posture, self.params.null_space.posture)

    def loop_law(self, delay: int = 0) -> LawModel:
        """The law as the check models it: exact at rest (the paper's with ``f = 0``)."""
        p, ns = self.params, self.params.null_space
        gains = task_pd_gains(float(p.kp), float(p.kd), p, self.voltage_scale, self.m, self.n,
                              float(ns.gain), float(ns.damping), delay)  # fmt: skip
        return LawModel(
            "task_pd", lambda q, Jt: task_feedback(Jt, gains), float(p.kd), delay, True, gains,
            "feedback", "task PD, linear: v = Sigma Jh^+ (A_d + kd ed + kp e) + the posture",
        )  # fmt: skip

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> None:  # fmt: skip
        task_pd_law(0, x, J, A, self._kernel_params, self._kernel_state, self._log1)
