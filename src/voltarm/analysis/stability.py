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
1`` is the worst case (one rule alone). ``alpha = 0`` freezes the estimator. The spectral radius
``rho`` of the closed-loop matrix over ``z = [dq, dqd, dI, V_prev, f]`` decides: ``rho < 1`` the
loop is asymptotically stable at that configuration, ``rho > 1`` it is not (a run will chatter
or diverge), ``rho = 1`` (to 1e-9) it drifts (e.g. an undamped null space of a redundant arm).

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
        rho: Spectral radius of the whole loop with the estimator at its centre (``w2 = 1/8``).
        rho_worst: The same with ``w2 = 1`` (one rule firing alone).
        joints: Each joint's own loop.
    """

    q: FloatArray
    time: float | None
    rho: float
    rho_worst: float
    joints: tuple[JointLoop, ...]


@dataclass(frozen=True)
class StabilityReport:
    """The verdict of :func:`check_loop` over several configurations.

    Attributes:
        verdict: ``"stable"``, ``"marginal"`` or ``"unstable"``.
        reason: One sentence that says why.
        checks: The configurations checked.
        sampling_period: T [s].
    """

    verdict: str
    reason: str
    checks: tuple[LoopCheck, ...] = field(default=())
    sampling_period: float = 0.0

    @property
    def rho(self) -> float:
        """The largest spectral radius over the configurations."""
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
            "spectral_radius": _finite(self.rho),
            "spectral_radius_worst": _finite(self.rho_worst),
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
        lines.append(f"{'configuration':<22}{'rho':>10}{'rho (w2 = 1)':>14}")
        for c in self.checks:
            where = "start" if c.time is None else f"path t = {c.time:.3g} s"
            lines.append(f"{where:<22}{c.rho:>10.6f}{c.rho_worst:>14.6f}")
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
    g = gains.alpha / 8.0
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
) -> LoopCheck:  # fmt: skip
    """The linearised loop at one configuration (see the module docstring)."""
    q = np.asarray(q, dtype=float)
    A, B, Ad, Bd = linearise_plant(robot, motors, q, T)
    _, _, Jt = task.kinematics(q)
    Jt = np.array(Jt)
    rho = spectral_radius(closed_loop_matrix(Ad, Bd, Jt, T, gains, 1.0 / 8.0))
    rho_worst = spectral_radius(closed_loop_matrix(Ad, Bd, Jt, T, gains, 1.0))
    joints = _joint_loops(robot, A, B, Ad, Bd, Jt, T, gains)
    return LoopCheck(q, time, rho, rho_worst, joints)


def check_loop(
    robot: Robot,
    motors: MotorBank,
    task: Task,
    T: float,
    configurations: Sequence[FloatArray],
    gains: LoopGains,
    times: Sequence[float | None] | None = None,
) -> StabilityReport:
    """Linearise the closed loop at each configuration and give a verdict.

    Args:
        robot, motors: The controller's nominal model (the plant without ``uncertainty``).
        task: The tracked coordinates.
        T: Sampling period [s].
        configurations: Where to linearise (the initial one first).
        gains: The law's numbers.
        times: The path time of each configuration (None for the start).

    Returns:
        The report; ``verdict`` is ``"unstable"`` when any configuration has ``rho > 1``.
    """
    stamps = list(times) if times is not None else [None] * len(configurations)
    checks = tuple(
        check_at(robot, motors, task, T, q, gains, t)
        for q, t in zip(configurations, stamps, strict=True)
    )
    worst = max(checks, key=lambda c: c.rho)
    where = "at the start" if worst.time is None else f"on the path at t = {worst.time:.3g} s"
    if not np.isfinite(worst.rho) or worst.rho > 1.0 + MARGINAL:
        bad = [j.name for j in worst.joints if j.rho > 1.0 + MARGINAL]
        fast = [j.name for j in worst.joints if j.ratio < 2.0]
        detail = ""
        if bad:
            detail = f"; unstable on its own: {', '.join(bad)}"
        elif fast:
            detail = f"; velocity loop faster than 2 T on {', '.join(fast)}"
        reason = (
            f"the linearised loop grows {where} (spectral radius {worst.rho:.6f} > 1){detail}: "
            "lower kd and kp or alpha, or use controller.gains: auto"
        )
        return StabilityReport("unstable", reason, checks, T)
    if worst.rho > 1.0 - MARGINAL:
        reason = (
            f"the linearised loop is marginal {where} (spectral radius {worst.rho:.9f}): a mode "
            "neither decays nor grows, e.g. the null space of a redundant arm "
            "(controller.null_space.gain)"
        )
        return StabilityReport("marginal", reason, checks, T)
    reason = f"every configuration checked decays (largest spectral radius {worst.rho:.6f})"
    return StabilityReport("stable", reason, checks, T)
