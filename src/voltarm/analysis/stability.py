"""The sampled-data closed loop of the paper's controller, linearised: a check before the run.

At a configuration ``q`` (at rest, gravity held by the equilibrium current ``I = r G / Km``)
the nominal electric arm ``xdot = F(x, v)`` (rigid body, rotor inertia, armature circuit) is
linearised by central differences and discretised exactly over one sampling period with the
voltage held (zero-order hold): ``x+ = Ad x + Bd v``. The controller's law (eq. 16, with the
voltage scale ``Sigma`` of :mod:`voltarm.control.design`) is linear in the errors once the path
is frozen at ``q`` (``e = -J dq``, ``ed = -J dqd``, ``edd = -(J dqd - V_prev) / T``):

    v = Sigma Jh^+ (-kd J dqd - kp J dq) + f + Sigma P_null (-k_null dq - d_null dqd)
    s = Sigma Jh^+ (-(J dqd - V_prev) / T - kd J dqd - kp J dq)
    f+ = f + alpha w2 s,    V_prev+ = J dqd

where ``w2 = sum_l w_l^2`` is the estimator's sensitivity: with equal consequents and the
premise at the centre of its sets every rule fires with ``w_l = 1/8``, so ``w2 = 1/8``; ``w2 =
1`` is the worst case (one rule alone). The state is ``z = [dq, dqd, dI, V_prev, phi]`` with
``f = U phi`` on the range of ``K = Sigma Jh^+`` (f moves only there).

**The verdict** is that of the loop with the estimator frozen (``alpha = 0``, f a constant
input): its spectral radius ``rho < 1`` means the loop decays at that configuration, ``rho > 1``
that a run will chatter or diverge, ``rho = 1`` (to 1e-9) that it drifts (e.g. the undamped null
space of a redundant arm). The adaptation is checked too, linearised at the centre of the sets:
a frozen-stable loop whose adaptation grows is ``at risk``. That second number is conservative:
the linearisation holds the consequents equal, but once they spread the estimator's output
depends on its premise (e, ed, edd), a learned feedback that can settle a loop the linear model
calls growing (seen on the SCARA at ``alpha = 0.5``) but does not always (``alpha = 0.7``
diverges). Saturation is not linear either; the check also refuses a configuration where holding
the arm against gravity takes more than a motor's voltage range (the loop saturates and winds
its estimator up), and finds a loop ``at risk`` where it leaves less than ``HEADROOM_MIN`` of it.

Per joint, the same loop is formed for that joint alone (the others held, the law's diagonal
entry ``(Sigma Jh^+ J)_ii``), which gives the joint's own radius and the time constant of its
velocity loop, ``tau_v = 1 / (k_ii kd b_i + 1 / tau_m,i)`` with ``b_i`` the joint's acceleration
per volt and ``tau_m,i`` its back-EMF time constant: a ``tau_v`` of a few sampling periods or less
means the voltage loop is faster than the sampling allows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from voltarm.actuators import MotorBank
from voltarm.robot import Robot, Task, damped_solve

FloatArray = np.ndarray

#: Radius within which a loop counts as marginal (neither decaying nor growing).
MARGINAL = 1e-9
#: Share of the amplifier's range that must be left after holding the arm against gravity.
HEADROOM_MIN = 0.2
#: Relative smallest singular value below which the task Jacobian counts as singular.
SINGULAR = 1e-9


@dataclass(frozen=True)
class LoopGains:
    """The numbers of the paper's law that the linear analysis needs.

    Attributes:
        kp: Position gain [1/s^2]. kd: Velocity gain [1/s]. alpha: Adaptation gain of eq. 29.
        jacobian_scale: ``Jh = jacobian_scale J``.
        voltage_scale: ``Sigma`` per joint [V s^2/rad].
        exact: Exact inverse of a square Jh (else damped least squares with ``damping``).
        damping: lambda of the damped least-squares inverse.
        k_null: Null-space gain. d_null: Null-space damping.
    """

    kp: float
    kd: float
    alpha: float
    jacobian_scale: float
    voltage_scale: FloatArray
    exact: bool = True
    damping: float = 0.0
    k_null: float = 0.0
    d_null: float = 0.0

    @classmethod
    def of(cls, controller: Any) -> LoopGains:
        """The gains of a :class:`~voltarm.control.FuzzyTaskSpaceController`."""
        p = controller.params
        return cls(
            kp=float(p.kp),
            kd=float(p.kd),
            alpha=float(p.alpha),
            jacobian_scale=float(p.jacobian_scale),
            voltage_scale=np.array(controller.voltage_scale, dtype=float),
            exact=controller.inverse == "exact",
            damping=float(p.damping),
            k_null=float(p.null_space.gain),
            d_null=float(p.null_space.damping),
        )

    def replace(self, **changes: Any) -> LoopGains:
        """A copy with some fields changed."""
        values = {name: getattr(self, name) for name in self.__dataclass_fields__}
        values.update(changes)
        return LoopGains(**values)


@dataclass(frozen=True)
class JointLoop:
    """One joint's own loop (the others held).

    Attributes:
        name: The joint. rho: Spectral radius of its sampled loop.
        tau_v: Time constant of its velocity loop [s]. ratio: ``tau_v / T``.
    """

    name: str
    rho: float
    tau_v: float
    ratio: float


@dataclass(frozen=True)
class LoopCheck:
    """The linearised loop at one configuration.

    Attributes:
        q: The configuration [rad, m]. time: Where on the path it is [s] (None: the start).
        rho_frozen: Spectral radius of the whole loop with the estimator frozen (``alpha = 0``):
            the verdict's number.
        rho: The same with the adaptation linearised at the centre of the sets (``w2 = 1/8``).
        rho_worst: The same with ``w2 = 1`` (one rule firing alone).
        joints: Each joint's own loop.
        holding: The voltage that holds the arm there against gravity, ``R r G / Km`` [V], (n,).
        v_max: The amplifier limits [V], (n,).
        sigma_min: The smallest singular value of the task Jacobian there; at a singular one the
            law's inverse does not exist and the radii are infinite.
    """

    q: FloatArray
    time: float | None
    rho_frozen: float
    rho: float
    rho_worst: float
    joints: tuple[JointLoop, ...]
    holding: FloatArray
    v_max: FloatArray
    sigma_min: float = float("nan")

    @property
    def headroom(self) -> float:
        """The smallest share of ``v_max`` left after holding the arm (negative: it cannot)."""
        return float(np.min(1.0 - np.abs(self.holding) / self.v_max))


@dataclass(frozen=True)
class StabilityReport:
    """The verdict of :func:`check_loop` over several configurations.

    Attributes:
        verdict: ``"stable"``, ``"at risk"`` (stable with the estimator frozen, growing with the
            adaptation linearised), ``"marginal"`` or ``"unstable"``.
        reason: One sentence that says why.
        checks: The configurations checked.
        sampling_period: T [s].
    """

    verdict: str
    reason: str
    checks: tuple[LoopCheck, ...] = field(default=())
    sampling_period: float = 0.0

    @property
    def rho_frozen(self) -> float:
        """The largest spectral radius with the estimator frozen over the configurations."""
        return max((c.rho_frozen for c in self.checks), default=float("nan"))

    @property
    def rho(self) -> float:
        """The largest spectral radius with the adaptation linearised (centre of the sets)."""
        return max((c.rho for c in self.checks), default=float("nan"))

    @property
    def rho_worst(self) -> float:
        """The largest worst-case spectral radius over the configurations."""
        return max((c.rho_worst for c in self.checks), default=float("nan"))

    @property
    def stable(self) -> bool:
        """Whether the loop is predicted not to grow (stable or marginal)."""
        return self.verdict != "unstable"

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (the start configuration's joints)."""
        first = self.checks[0] if self.checks else None
        return {
            "verdict": self.verdict,
            "reason": self.reason,
            "spectral_radius_frozen": _finite(self.rho_frozen),
            "spectral_radius_adaptive": _finite(self.rho),
            "spectral_radius_adaptive_worst": _finite(self.rho_worst),
            "configurations": len(self.checks),
            "joints": [
                {
                    "joint": j.name,
                    "spectral_radius": _finite(j.rho),
                    "tau_v_s": _finite(j.tau_v),
                    "tau_v_over_T": _finite(j.ratio),
                }
                for j in (first.joints if first else ())
            ],
        }

    def table(self) -> str:
        """A plain-text table: per joint at the start, then the radius at each configuration."""
        lines = [f"{'joint':<22}{'rho':>10}{'tau_v [ms]':>12}{'tau_v/T':>10}  note"]
        if self.checks:
            for j in self.checks[0].joints:
                note = ""
                if j.rho > 1.0 + MARGINAL:
                    note = "unstable alone"
                elif j.ratio < 2.0:
                    note = "velocity loop faster than 2 T"
                lines.append(
                    f"{j.name[:21]:<22}{j.rho:>10.6f}{1e3 * j.tau_v:>12.3g}{j.ratio:>10.3g}  {note}"
                )
        lines.append("")
        head = f"{'configuration':<22}{'rho frozen':>12}{'adaptive':>12}{'(w2 = 1)':>12}"
        lines.append(head + f"{'holding / v_max':>17}")
        for c in self.checks:
            where = "start" if c.time is None else f"path t = {c.time:.3g} s"
            share = float(np.max(np.abs(c.holding) / c.v_max))
            lines.append(
                f"{where:<22}{c.rho_frozen:>12.6f}{c.rho:>12.6f}{c.rho_worst:>12.6f}"
                f"{100 * share:>16.0f}%"
            )
        return "\n".join(lines)


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def equilibrium(robot: Robot, motors: MotorBank, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The current and voltage that hold the arm at rest at ``q``: ``I = r G / Km``, ``v = R I``."""
    current = np.asarray(motors.r) * robot.gravity(q) / np.asarray(motors.Km)
    return current, np.asarray(motors.R) * current


def linearise_plant(
    robot: Robot, motors: MotorBank, q: FloatArray, sampling_period: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The nominal plant at rest at ``q``: continuous ``(A, B)`` and ZOH-discretised ``(Ad, Bd)``.

    Returns:
        ``A`` (3n x 3n), ``B`` (3n x n), ``Ad``, ``Bd`` for the state ``[q, qd, I]`` and input v.
    """
    from voltarm.plant import ElectricArm

    arm = ElectricArm(robot, motors, backend="pinocchio")
    n = robot.nv
    current, v0 = equilibrium(robot, motors, q)
    x0 = np.concatenate([q, np.zeros(n), current])
    zero = np.zeros(n)
    A = np.empty((3 * n, 3 * n))
    B = np.empty((3 * n, n))
    for j in range(3 * n):
        h = 1e-6 * max(1.0, abs(x0[j]))
        dx = np.zeros(3 * n)
        dx[j] = h
        A[:, j] = (arm.derivative(x0 + dx, v0, zero) - arm.derivative(x0 - dx, v0, zero)) / (2 * h)
    for j in range(n):
        h = 1e-6 * max(1.0, abs(v0[j]))
        dv = np.zeros(n)
        dv[j] = h
        B[:, j] = (arm.derivative(x0, v0 + dv, zero) - arm.derivative(x0, v0 - dv, zero)) / (2 * h)
    big = np.zeros((4 * n, 4 * n))
    big[: 3 * n, : 3 * n] = A * sampling_period
    big[: 3 * n, 3 * n :] = B * sampling_period
    E = scipy.linalg.expm(big)
    return A, B, E[: 3 * n, : 3 * n], E[: 3 * n, 3 * n :]


def _law(Jt: FloatArray, gains: LoopGains) -> tuple[FloatArray, FloatArray]:
    """``K = Sigma Jh^+`` (n x m) and ``Sigma P_null`` (n x n) at this Jacobian."""
    m, n = Jt.shape
    Jh = gains.jacobian_scale * Jt
    if gains.exact and m == n:
        pinv = np.linalg.inv(Jh)
    else:
        pinv = damped_solve(Jh, np.eye(m), gains.damping)
    sigma = np.asarray(gains.voltage_scale, dtype=float)
    if sigma.ndim < 2:
        sigma = np.diag(np.broadcast_to(sigma, (n,)))
    null = np.eye(n) - pinv @ Jh
    return sigma @ pinv, sigma @ null


def closed_loop_matrix(
    Ad: FloatArray, Bd: FloatArray, Jt: FloatArray, T: float, gains: LoopGains, w2: float
) -> FloatArray:
    """The linear closed loop ``z+ = M z`` over ``z = [dq, dqd, dI, V_prev, f]``.

    Args:
        Ad, Bd: The discretised plant. Jt: The task Jacobian (m x n). T: Sampling period [s].
        gains: The law's numbers. w2: The estimator's sensitivity ``sum_l w_l^2``.
    """
    m, n = Jt.shape
    K, SP = _law(Jt, gains)
    KJ = K @ Jt
    Kv = np.zeros((n, 3 * n))  # v = Kv x + f
    Kv[:, :n] = -gains.kp * KJ - gains.k_null * SP
    Kv[:, n : 2 * n] = -gains.kd * KJ - gains.d_null * SP
    Ks = np.zeros((n, 3 * n))  # s = Ks x + (K / T) V_prev
    Ks[:, :n] = -gains.kp * KJ
    Ks[:, n : 2 * n] = -(1.0 / T + gains.kd) * KJ
    g = gains.alpha * w2
    if g == 0.0:  # a frozen estimator is a constant input
        return Ad + Bd @ Kv
    # s always lies in the range of K: f moves only there (its other components are constant
    # inputs, unit modes that neither grow nor decay), so the estimator's state is f = U phi.
    U, sv, _ = np.linalg.svd(K, full_matrices=False)
    U = U[:, sv > 1e-12 * max(float(sv[0]), 1e-300)] if sv.size else U[:, :0]
    r = U.shape[1]
    size = 3 * n + m + r
    M = np.zeros((size, size))
    M[: 3 * n, : 3 * n] = Ad + Bd @ Kv
    M[: 3 * n, 3 * n + m :] = Bd @ U
    M[3 * n : 3 * n + m, n : 2 * n] = Jt
    M[3 * n + m :, : 3 * n] = g * U.T @ Ks
    M[3 * n + m :, 3 * n : 3 * n + m] = g * U.T @ K / T
    M[3 * n + m :, 3 * n + m :] = np.eye(r)
    return M


def spectral_radius(M: FloatArray) -> float:
    """The largest modulus of the eigenvalues of M."""
    if M.size == 0:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def _joint_loops(
    robot: Robot, A: FloatArray, B: FloatArray, Ad: FloatArray, Bd: FloatArray, Jt: FloatArray,
    T: float, gains: LoopGains,
) -> tuple[JointLoop, ...]:  # fmt: skip
    n = robot.nv
    K, SP = _law(Jt, gains)
    KJ = K @ Jt
    out = []
    g = 0.0  # the estimator frozen, as in the verdict
    for i, name in enumerate(robot.joint_names):
        idx = [i, n + i, 2 * n + i]
        ad = Ad[np.ix_(idx, idx)]
        bd = Bd[idx, i]
        k = KJ[i, i]
        kv = np.array([-gains.kp * k - gains.k_null * SP[i, i],
                       -gains.kd * k - gains.d_null * SP[i, i], 0.0])  # fmt: skip
        ks = np.array([-gains.kp * k, -(1.0 / T + gains.kd) * k, 0.0])
        M = np.zeros((5, 5))
        M[:3, :3] = ad + np.outer(bd, kv)
        M[:3, 4] = bd
        M[3, 1] = 1.0
        M[4, :3] = g * ks
        M[4, 3] = g * k / T
        M[4, 4] = 1.0
        # a joint the law does not reach (k = 0) has no estimator loop of its own
        rho = spectral_radius(M if g > 0 and abs(k) > 1e-12 else M[:3, :3])
        # velocity loop with the current in quasi-steady state
        a_qi, a_iq, a_ii, b_i = (
            A[n + i, 2 * n + i],
            A[2 * n + i, n + i],
            A[2 * n + i, 2 * n + i],
            B[2 * n + i, i],
        )
        accel_per_volt = -a_qi * b_i / a_ii
        back_emf = -(A[n + i, n + i] - a_qi * a_iq / a_ii)
        rate = k * gains.kd * accel_per_volt + back_emf + gains.d_null * SP[i, i] * accel_per_volt
        tau_v = 1.0 / rate if rate > 0 else float("inf")
        out.append(JointLoop(name, rho, tau_v, tau_v / T))
    return tuple(out)


def check_at(
    robot: Robot, motors: MotorBank, task: Task, T: float, q: FloatArray, gains: LoopGains,
    time: float | None = None,
    plant: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None,
) -> LoopCheck:  # fmt: skip
    """The linearised loop at one configuration (see the module docstring).

    Args:
        plant: :func:`linearise_plant` at ``q`` when already computed (it does not depend on
            the gains).
    """
    q = np.asarray(q, dtype=float)
    A, B, Ad, Bd = plant if plant is not None else linearise_plant(robot, motors, q, T)
    _, _, Jt = task.kinematics(q)
    Jt = np.array(Jt)
    _, holding = equilibrium(robot, motors, q)
    v_max = np.asarray(motors.v_max, dtype=float)
    sigma_min = float(np.linalg.svd(Jt, compute_uv=False)[-1])
    exact_square = gains.exact and Jt.shape[0] == Jt.shape[1]
    if sigma_min <= SINGULAR * max(1.0, float(np.abs(Jt).max())) and (
        exact_square or gains.damping == 0.0
    ):
        inf = float("inf")
        return LoopCheck(q, time, inf, inf, inf, (), holding, v_max, sigma_min)
    rho_frozen = spectral_radius(closed_loop_matrix(Ad, Bd, Jt, T, gains, 0.0))
    rho = spectral_radius(closed_loop_matrix(Ad, Bd, Jt, T, gains, 1.0 / 8.0))
    rho_worst = spectral_radius(closed_loop_matrix(Ad, Bd, Jt, T, gains, 1.0))
    joints = _joint_loops(robot, A, B, Ad, Bd, Jt, T, gains)
    return LoopCheck(q, time, rho_frozen, rho, rho_worst, joints, holding, v_max, sigma_min)


def check_loop(
    robot: Robot,
    motors: MotorBank,
    task: Task,
    T: float,
    configurations: Sequence[FloatArray],
    gains: LoopGains,
    times: Sequence[float | None] | None = None,
    auto: bool = False,
) -> StabilityReport:
    """Linearise the closed loop at each configuration and give a verdict.

    Args:
        robot, motors: The controller's nominal model (the plant without ``uncertainty``).
        task: The tracked coordinates.
        T: Sampling period [s].
        configurations: Where to linearise (the initial one first).
        gains: The law's numbers.
        times: The path time of each configuration (None for the start).
        auto: The gains come from ``gains: auto`` (the advice then differs).

    Returns:
        The report; ``verdict`` is ``"unstable"`` when, with the estimator frozen, any
        configuration has ``rho > 1`` or the motors cannot hold the arm against gravity.
    """
    stamps = list(times) if times is not None else [None] * len(configurations)
    checks = tuple(
        check_at(robot, motors, task, T, q, gains, t)
        for q, t in zip(configurations, stamps, strict=True)
    )

    def at(check: LoopCheck) -> str:
        return "at the start" if check.time is None else f"on the path at t = {check.time:.3g} s"

    hint = (
        "the rule of gains: auto found no bandwidth at which it decays; set kp, kd and alpha "
        "lower by hand, or look at the motors and the task"
        if auto
        else "lower kd and kp, or use controller.gains: auto"
    )
    singular = [c for c in checks if not np.isfinite(c.rho_frozen)]
    if singular:
        c = singular[0]
        reason = (
            f"the task Jacobian is singular {at(c)} (smallest singular value {c.sigma_min:.3g}): "
            "the law's Jh^-1 does not exist there; start elsewhere (robot.initial), choose a task "
            "frame off the joint axes, or use controller.inverse: dls with a damping"
        )
        return StabilityReport("unstable", reason, checks, T)
    weakest = min(checks, key=lambda c: c.headroom)
    ratio = np.abs(weakest.holding) / weakest.v_max
    i_weak = int(np.argmax(ratio))
    gravity = (
        f"gravity: joint {robot.joint_names[i_weak]!r} needs {abs(weakest.holding[i_weak]):.3g} "
        f"V to hold the arm {at(weakest)} ({100 * ratio[i_weak]:.0f} % of its v_max = "
        f"{weakest.v_max[i_weak]:g} V)"
    )
    if ratio[i_weak] >= 1.0:
        reason = (
            f"{gravity}: the motor cannot hold it; give a motor table with more torque at the "
            "joint (a smaller gear ratio r, a larger Km or v_max)"
        )
        return StabilityReport("unstable", reason, checks, T)
    worst = max(checks, key=lambda c: c.rho_frozen)
    if worst.rho_frozen > 1.0 + MARGINAL:
        bad = [j.name for j in worst.joints if j.rho > 1.0 + MARGINAL]
        fast = [j.name for j in worst.joints if j.ratio < 2.0]
        detail = ""
        if bad:
            detail = f"; unstable on its own: {', '.join(bad)}"
        elif fast:
            detail = f"; velocity loop faster than 2 T on {', '.join(fast)}"
        reason = (
            f"with the estimator frozen the linearised loop grows {at(worst)} (spectral radius "
            f"{worst.rho_frozen:.6f} > 1){detail}: {hint}"
        )
        return StabilityReport("unstable", reason, checks, T)
    adaptive = max(checks, key=lambda c: c.rho)
    if adaptive.rho > 1.0 + MARGINAL:
        reason = (
            f"with the estimator frozen every configuration decays (largest spectral radius "
            f"{worst.rho_frozen:.6f}), but with the adaptation linearised at the centre of its "
            f"sets the loop grows {at(adaptive)} (spectral radius {adaptive.rho:.6f}): the "
            "estimator may still settle, by learning a feedback through its premise, or the run "
            "may chatter and diverge; a lower alpha removes the doubt"
        )
        return StabilityReport("at risk", reason, checks, T)
    if weakest.headroom < HEADROOM_MIN:
        reason = (
            f"{gravity}: less than {100 * HEADROOM_MIN:.0f} % of its range is left to move it, "
            "so the loop may saturate; a motor table with more torque at the joint removes the "
            "doubt"
        )
        return StabilityReport("at risk", reason, checks, T)
    if worst.rho_frozen > 1.0 - MARGINAL:
        reason = (
            f"the linearised loop is marginal {at(worst)} (spectral radius "
            f"{worst.rho_frozen:.9f}): a mode neither decays nor grows, e.g. the self-motion of "
            "a redundant arm without a posture (controller.null_space.gain), or a joint the task "
            "does not see"
        )
        return StabilityReport("marginal", reason, checks, T)
    reason = (
        f"every configuration checked decays, with the estimator frozen (largest spectral radius "
        f"{worst.rho_frozen:.6f}) and with its adaptation linearised ({adaptive.rho:.6f})"
    )
    return StabilityReport("stable", reason, checks, T)
