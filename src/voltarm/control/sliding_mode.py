"""Baseline: discrete sliding-mode voltage control with an uncertainty bound (the approach the
paper contrasts itself with).

With the task-space sliding variable ``sigma = ed + lam e`` and its joint-space image
``s = Sigma Jh^+ sigma``:

    v = Sigma Jh^+ (A_d + lam ed) + K sat(s / phi) + Sigma P (k_null (q_p - q) - d_null qd)

``K`` [V] is the uncertainty bound; ``phi`` the boundary layer (0: the discontinuous ``sign``,
whose chattering then shows in the voltages); ``A_d = edd + A`` as measured; ``Sigma`` the
voltage scale (the identity by default: ``s = Jh^+ sigma``, the law as first written) and a
null-space posture for a redundant arm (off by default).

Inside the boundary layer the switching term is the linear feedback ``eta s`` with
``eta = K / phi`` [1/s], and the law is task PD with ``kd = lam + eta``, ``kp = lam eta``: the
error obeys ``(d/dt + lam)(d/dt + eta) e = 0`` once ``Sigma`` is the arm's. ``gains: auto``
(:func:`sliding_mode_rule`; docs/gains.md, section 7.3) makes both rates half the velocity
loop's (critical damping, the paper's controller's ``kd`` and ``kd^2/4``):
``lam = eta = kd/2``, ``kd = 0.5 / (T/2 + L/R + d T)``; the bound ``K`` from the voltage the
nominal arm needs against gravity along the path (:func:`bound_from_gravity`); ``phi = K / eta``.

The law's one implementation is :func:`sliding_mode_law` (position and pose tasks); the
compiled tick :func:`sliding_mode_tick` measures the task first, and both loops call it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, PositiveFloat

from voltarm.actuators import MotorBank
from voltarm.analysis.law_loop import LawAt, LawModel, task_feedback
from voltarm.analysis.loop_model import LoopGains, equilibrium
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
#: ``gains: auto``: the bound is this many times the largest voltage gravity needs on the path.
BOUND_MARGIN = 1.5
#: ... and lies within these shares of the smallest ``v_max``.
BOUND_RANGE = (0.1, 0.5)


class SlidingModeParams(ControllerParams):
    """Surface slope ``lam`` [1/s], bound ``K`` [V], boundary layer ``phi`` [rad/s with the
    voltage scale 1], the voltage scale and a null-space posture.

    Attributes:
        gains: ``"manual"``: the values as given; ``"auto"``: ``lam``, ``bound``,
            ``boundary``, the voltage scale and, on a redundant arm, the null-space gains
            that the configuration does not set, from the nominal model and the sampling
            period (docs/gains.md, section 7.3).
        voltage_scale: ``Sigma`` [V s^2/rad, or V s^2/m for a prismatic joint]: a number, a
            list (a diagonal), an n x n matrix, or ``"model"`` (as the paper's controller's);
            1 is the law as first written.
        lam: Surface slope `lam` of `sigma = ed + lam e` [1/s].
        bound: Uncertainty bound `K` [V].
        boundary: Boundary layer `phi` of `sat(s / phi)` (0: `sign`) [rad/s with the voltage
            scale 1; V s in general, as ``s = Sigma Jh^+ sigma``].
        jacobian_scale: The controller uses `Jh = jacobian_scale * J`.
        damping: lambda of the damped least-squares inverse [m/rad].
        null_space: Posture term for redundant arms (as the paper's controller's).
    """

    gains: Literal["manual", "auto"] = "manual"
    voltage_scale: VoltageScale = 1.0
    lam: PositiveFloat = 50.0
    bound: PositiveFloat = 10.0
    boundary: float = Field(default=0.02, ge=0.0)
    jacobian_scale: PositiveFloat = 1.0
    damping: float = Field(default=0.0, ge=0.0)
    null_space: NullSpace = NullSpace()

    def resolve(self, setting: ControllerSetting) -> Resolved:
        """``gains: auto`` by :func:`sliding_mode_rule`, ``voltage_scale: model`` at q0."""
        if self.gains != "auto":
            return Resolved(manual_scale(self, setting))
        params, chosen, motion = apply_rule(self, setting, sliding_mode_rule(self, setting))
        return Resolved(params, chosen, motion)


def layer_gains(
    lam: float, bound: float, boundary: float, params: SlidingModeParams, sigma: FloatArray,
    m: int, n: int, k_null: float, d_null: float, delay: int,
) -> LoopGains:  # fmt: skip
    """The law inside its boundary layer as task PD: ``kd = lam + eta``, ``kp = lam eta``,
    ``eta = K / phi`` (with ``phi = 0``, the sign law, only the equivalent control:
    ``kd = lam``, ``kp`` vanishing)."""
    eta = bound / boundary if boundary > 0.0 else 0.0
    damping = float(params.damping)
    exact = choose_inverse("auto", m, n, damping) == "exact"
    return LoopGains(lam * eta, lam + eta, 0.0, float(params.jacobian_scale),
                     np.asarray(sigma, dtype=float), exact, damping, k_null, d_null,
                     delay)  # fmt: skip


def bound_from_gravity(setting: ControllerSetting) -> float:
    """``K`` [V]: :data:`BOUND_MARGIN` times the largest voltage that holds the nominal arm
    against gravity at the start and along the path (``R r G / Km``, the part of the lumped
    uncertainty a model gives before the run), within :data:`BOUND_RANGE` of the smallest
    ``v_max``."""
    qs = [setting.q0, *setting.configurations]
    hold = max(float(np.max(np.abs(equilibrium(setting.robot, setting.motors, q)[1]))) for q in qs)
    v_max = float(np.min(np.asarray(setting.motors.v_max, dtype=float)))
    low, high = BOUND_RANGE
    return float(np.clip(BOUND_MARGIN * hold, low * v_max, high * v_max))


def sliding_mode_rule(params: SlidingModeParams, setting: ControllerSetting) -> Rule:
    """The rule of ``gains: auto`` for the sliding mode (see the module docstring)."""

    robot, motors, task = setting.robot, setting.motors, setting.task
    keys = ("lam", "bound", "boundary", "voltage_scale", "null_space.gain", "null_space.damping")
    fixed = configured(params, keys)
    sigma = voltage_scale_matrix(fixed.get("voltage_scale", "model"), robot, motors, setting.q0)
    kd = velocity_rate(motors, setting.sampling_period, setting.delay)
    lam = float(fixed.get("lam", kd / 2.0))
    bound = float(fixed.get("bound", bound_from_gravity(setting)))
    eta = kd / 2.0
    redundant = task.m < robot.nv
    values = (
        RuleValue("lam", lam, 1, f"kd/2, kd = {kd_why(setting.delay)}", " 1/s"),
        RuleValue("bound", bound, 0, f"{BOUND_MARGIN} x the largest gravity voltage on the path, "
                  f"within {BOUND_RANGE[0]:g} to {BOUND_RANGE[1]:g} v_max", " V"),
        RuleValue("boundary", bound / eta, -1, "K/eta, eta = kd/2", " V s"),
        *null_rule(kd, redundant),
    )  # fmt: skip

    def gains(v: dict[str, float]) -> LoopGains:
        return layer_gains(v["lam"], v["bound"], v["boundary"], params, sigma, task.m, robot.nv,
                           v.get("null_space.gain", 0.0), v.get("null_space.damping", 0.0),
                           setting.delay)  # fmt: skip

    def law_at(v: dict[str, float]) -> LawAt:
        g = gains(v)
        return lambda q, Jt: task_feedback(Jt, g)

    def ideal(v: dict[str, float]) -> tuple[LoopGains, IdealMode]:
        return gains(v), "feedback"

    return Rule(
        "sliding_mode",
        scale_head(fixed),
        values,
        fixed,
        law_at,
        ideal if redundant else None,
        sigma,
    )


class SlidingModeKernelParams(NamedTuple):
    """Surface slope ``lam`` [1/s], bound ``K`` [V], boundary layer ``phi`` (0: sign), the
    voltage scale (n, n) (``unit``: the identity), the null-space gain and damping (0: off)."""

    law: TaskLaw
    lam: float
    bound: float
    boundary: float
    vscale: np.ndarray
    unit: bool
    k_null: float
    d_null: float


class SlidingModeState(NamedTuple):
    """The task measurement's memory and the null-space posture's."""

    task: TaskState
    posture: Posture


@njit(cache=True, error_model="numpy")
def sliding_mode_law(
    k: int, x: np.ndarray, J: np.ndarray, A: np.ndarray, prm: SlidingModeKernelParams,
    st: SlidingModeState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """``s = Sigma Jh^+ (ed + lam e)``, ``v = Sigma (Jh^+ (a_ref + lam ed) + P (...)) +
    K sat(s / phi)`` (``sign`` for phi = 0), from row k's errors; s goes to ``log.extra``."""
    m = A.shape[0]
    e, ed, edd = log.e[k], log.ed[k], log.edd[k]
    rhs = np.empty((m, 2))
    for i in range(m):
        rhs[i, 0] = (edd[i] + A[i]) + prm.lam * ed[i]
        rhs[i, 1] = ed[i] + prm.lam * e[i]
    Jh = scaled(J, prm.law.scale)
    sol = inverse_apply(Jh, rhs, prm.law.exact, prm.law.damping)
    n = sol.shape[0]
    u = np.empty(n)
    s_joint = np.empty(n)
    for i in range(n):
        u[i] = sol[i, 0]
        s_joint[i] = sol[i, 1]
    if prm.k_null > 0.0 or prm.d_null > 0.0:
        null_space_into(x, Jh, prm.k_null, prm.d_null, prm.law.damping, st.posture, u)
    scale_into(prm.vscale, prm.unit, s_joint, log.extra, k)
    scale_into(prm.vscale, prm.unit, u, log.v_cmd, k)
    for i in range(n):
        s = log.extra[k, i]
        sw = np.sign(s) if prm.boundary == 0.0 else min(max(s / prm.boundary, -1.0), 1.0)
        log.v_cmd[k, i] = log.v_cmd[k, i] + prm.bound * sw


@inner
def sliding_mode_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: SlidingModeKernelParams, st: SlidingModeState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task measurement, then :func:`sliding_mode_law`."""
    J, A, _ = measure_into(k, x, X_d, V_d, A_d, tree, prm.law, st.task, log)
    sliding_mode_law(k, x, J, A, prm, st, log)


register_tick(SlidingModeKernelParams, sliding_mode_tick)


@register("sliding_mode", SlidingModeParams)
class SlidingModeController(TaskController):
    """Discrete sliding-mode voltage control with an uncertainty bound and a boundary layer."""

    params: SlidingModeParams
    extra = "s"

    def __init__(
        self, robot: Robot, motors: MotorBank, sampling_period: float,
        params: SlidingModeParams, task: Task | None = None, compiled: bool = True,
    ) -> None:  # fmt: skip
        posture = params.null_space.posture
        q_ref = robot.neutral() if posture is None else np.asarray(posture, dtype=float)
        #: ``Sigma`` as an n x n matrix (``model`` at the posture, else at the neutral
        #: configuration; an experiment resolves it at the initial configuration before).
        self.voltage_scale = scale_matrix(params.voltage_scale, robot, motors, q_ref)
        self._posture = posture_state(robot.nv, posture)
        super().__init__(robot, motors, sampling_period, params, task, compiled)

    def _kernel(self) -> tuple[SlidingModeKernelParams, SlidingModeState]:
        p, ns = self.params, self.params.null_space
        unit = bool(np.array_equal(self.voltage_scale, np.eye(self.n)))
        prm = SlidingModeKernelParams(self._law(), float(p.lam), float(p.bound),
                                      float(p.boundary), self.voltage_scale.copy(), unit,
                                      float(ns.gain), float(ns.damping))  # fmt: skip
        return prm, SlidingModeState(self._task_state, self._posture)

    def reset(self) -> None:
        """Forget the previous task velocity and the posture taken at the first tick."""
        super().reset()
        reset_posture(self._posture, self.params.null_space.posture)

    def loop_law(self, delay: int = 0) -> LawModel:
        """The law as the check models it: inside its boundary layer (task PD with
        ``kd = lam + eta``, ``kp = lam eta``); the saturated switching beyond it is not."""
        p, ns = self.params, self.params.null_space
        gains = layer_gains(float(p.lam), float(p.bound), float(p.boundary), p,
                            self.voltage_scale, self.m, self.n, float(ns.gain),
                            float(ns.damping), delay)  # fmt: skip
        held = layer_gains(float(p.lam), float(p.bound), 0.0, p, self.voltage_scale, self.m,
                           self.n, float(ns.gain), float(ns.damping), delay)  # fmt: skip
        findings: tuple[tuple[str, str, str], ...] = ()
        if p.boundary > 0.0:
            summary = (f"sliding mode inside its boundary layer (|s| < phi = {p.boundary:.4g}): "
                       f"task PD with kd = lam + K/phi = {gains.kd:.4g}, kp = lam K/phi = "
                       f"{gains.kp:.4g}")  # fmt: skip
            missing = (f"the sliding mode beyond its boundary layer (|s| > phi: the feedback "
                       f"capped at the bound K = {p.bound:g} V)",)  # fmt: skip
        else:
            summary = ("sliding mode with sign: only its equivalent control, "
                       "v = Sigma Jh^+ (A_d + lam ed)")  # fmt: skip
            missing = (f"the switching term K sign(s) (boundary 0): it chatters by design, by "
                       f"up to K = {p.bound:g} V",)  # fmt: skip
            findings = (("at risk", "chatter", (
                f"controller.boundary is 0: the sign law switches by ±K = ±{p.bound:g} V at "
                "every tick near the surface (it chatters by design); a boundary layer "
                "(controller.boundary > 0) makes it linear there")),)  # fmt: skip
        return LawModel("sliding_mode", lambda q, Jt: task_feedback(Jt, gains), float(gains.kd),
                        delay, True, gains, "feedback", summary, missing,
                        lambda q, Jt: task_feedback(Jt, held), findings)  # fmt: skip

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> None:  # fmt: skip
        sliding_mode_law(0, x, J, A, self._kernel_params, self._kernel_state, self._log1)
