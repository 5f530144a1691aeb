"""The sampled-data closed loop of the paper's controller, linearised at one configuration.

At a configuration ``q`` (at rest, gravity held by the equilibrium current ``I = r G / Km``)
the nominal electric arm ``xdot = F(x, v)`` (rigid body, rotor inertia, armature circuit) is
linearised by central differences and discretised exactly over one sampling period with the
voltage held (zero-order hold): ``x+ = Ad x + Bd v``. The law (eq. 16, with the voltage scale
``Sigma`` of :mod:`voltarm.control.design`) is linear in the measured errors once the path is
frozen at ``q`` (``e = -J dq_m``, ``ed = -J dqd_m``, ``edd = (V_prev - J dqd_m) / T``):

    v = K (-kd J dqd_m - kp J dq_m) + f + Sigma P_null (-k_null dq_m - d_null dqd_m)
    f = U phi + G_e u_e + G_ed u_ed + G_edd u_edd        (the estimator, linearised)
    s = K (edd + kd ed + kp e),     phi+ = phi + alpha w2 U^T s,     V_prev+ = J dqd_m

with ``K = Sigma Jh^+``. Three things the paper's analysis leaves out enter exactly:

- **The sensor's delay** of d ticks: the measurement ``[dq_m, dqd_m]`` is the state of d ticks
  ago, held in a delay line of d slots (``z^-d``).
- **The estimator's premise.** Its output depends on its inputs ``u`` (the task errors, or their
  joint projections ``Jh^+ e, ...``) through the membership functions: ``G_ij = d f_i / d u_ij =
  sum_l ybar_il d w_l / d u_ij``, zero while the consequents are equal, but once they have spread
  a learned feedback of gain ``G`` (about the spread over the set's width, ``D c / sigma^2``)
  acts on the errors; through ``edd`` (a backward difference, 1/T) it is the loop's fastest path.
- **The adaptation** with its sensitivity ``w2 = sum_l w_l^2`` (1/8 at the centre of the sets, 1
  at worst): ``f = U phi`` on the range of K, where s lives.

The state is ``z = [dq, dqd, dI, delay line (2 n d), V_prev (m), phi (r)]``; measurement noise
``w = [w_q, w_qd]`` enters where the measurement does (:meth:`LoopModel.noise_input`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from voltarm.actuators import MotorBank
from voltarm.errors import ParameterError
from voltarm.robot import Robot, damped_solve

FloatArray = np.ndarray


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
        delay: The sensor's delay [ticks].
        joint_premise: The estimator's inputs are ``Jh^+ (e, ed, edd)`` (else ``(e, ed, edd)``).
        centers, widths: The membership sets of ``e, ed, edd`` (c, sigma).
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
    delay: int = 0
    joint_premise: bool = False
    centers: tuple[float, float, float] = (0.1, 0.5, 5.0)
    widths: tuple[float, float, float] = (0.1, 0.5, 5.0)

    @classmethod
    def of(cls, controller: Any, delay: int = 0) -> LoopGains:
        """The gains of a :class:`~voltarm.control.FuzzyTaskSpaceController`."""
        p = controller.params
        est = controller.estimator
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
            delay=int(delay),
            joint_premise=controller.premise == "joint",
            centers=tuple(float(c) for c in est.centers),  # type: ignore[arg-type]
            widths=tuple(float(w) for w in est.widths),  # type: ignore[arg-type]
        )

    @classmethod
    def of_params(cls, params: Any, n: int, m: int, delay: int = 0) -> LoopGains:
        """The gains of resolved :class:`~voltarm.control.fuzzy_task_space.FuzzyTaskSpaceParams`
        (numbers for ``voltage_scale``; ``inverse`` and ``premise`` as
        :meth:`~voltarm.control.fuzzy_task_space.FuzzyTaskSpaceParams.resolved_for` chose them)
        for n joints and m task coordinates.

        Raises:
            ParameterError: If ``premise`` or ``inverse`` is still ``auto``.
        """
        if params.inverse == "auto" or params.premise == "auto":
            raise ParameterError(
                f"LoopGains.of_params: premise {params.premise!r}, inverse {params.inverse!r}; "
                f"resolve them first for {n} joints and {m} task coordinates "
                "(FuzzyTaskSpaceParams.resolved_for)"
            )
        inverse, premise = params.inverse, params.premise
        scale = np.asarray(params.voltage_scale, dtype=float)
        if scale.ndim < 2:
            scale = np.diag(np.broadcast_to(scale, (n,)))
        mb = params.membership
        return cls(
            kp=float(params.kp), kd=float(params.kd), alpha=float(params.alpha),
            jacobian_scale=float(params.jacobian_scale), voltage_scale=scale,
            exact=inverse == "exact", damping=float(params.damping),
            k_null=float(params.null_space.gain), d_null=float(params.null_space.damping),
            delay=int(delay), joint_premise=premise == "joint",
            centers=(float(mb.e.center), float(mb.ed.center), float(mb.edd.center)),
            widths=(float(mb.e.width), float(mb.ed.width), float(mb.edd.width)),
        )  # fmt: skip

    def replace(self, **changes: Any) -> LoopGains:
        """A copy with some fields changed."""
        values = {name: getattr(self, name) for name in self.__dataclass_fields__}
        values.update(changes)
        return LoopGains(**values)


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
    from voltarm.plants import electric_arm

    arm = electric_arm(robot, motors, backend="pinocchio")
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


def law_matrices(Jt: FloatArray, gains: LoopGains) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``K = Sigma Jh^+`` (n x m), ``Sigma P_null`` (n x n) and ``Jh^+`` (n x m) at this
    Jacobian."""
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
    return sigma @ pinv, sigma @ null, pinv


def spectral_radius(M: FloatArray) -> float:
    """The largest modulus of the eigenvalues of M."""
    if M.size == 0:
        return 0.0
    if not np.all(np.isfinite(M)):
        return float("inf")
    return float(np.max(np.abs(np.linalg.eigvals(M))))


@dataclass(frozen=True)
class LoopModel:
    """The linearised loop at one configuration, ``z+ = M z + N w`` (see the module docstring).

    Attributes:
        Ad, Bd: The discretised plant. Jt: The task Jacobian (m x n). T: Sampling period [s].
        gains: The law's numbers (with the delay and the premise). w2: The estimator's
            sensitivity ``sum_l w_l^2`` (0: the estimator frozen).
        premise: ``G`` (n x 3), ``d f_i / d u_ij`` of the learned consequents (zeros: equal).
    """

    Ad: FloatArray
    Bd: FloatArray
    Jt: FloatArray
    T: float
    gains: LoopGains
    w2: float = 0.0
    premise: FloatArray | None = None
    _cache: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def n(self) -> int:
        """Joints."""
        return int(self.Jt.shape[1])

    @property
    def m(self) -> int:
        """Task coordinates."""
        return int(self.Jt.shape[0])

    def _parts(self) -> dict[str, Any]:
        """The blocks that do not depend on the premise's scale (computed once)."""
        if self._cache:
            return self._cache
        g, Jt, T = self.gains, self.Jt, self.T
        m, n, d = self.m, self.n, g.delay
        K, SP, pinv = law_matrices(Jt, g)
        KJ = K @ Jt
        U, sv, _ = np.linalg.svd(K, full_matrices=False)
        U = U[:, sv > 1e-12 * max(float(sv[0]), 1e-300)] if sv.size else U[:, :0]
        r = U.shape[1] if g.alpha * self.w2 > 0 else 0
        nx, nb = 3 * n, 2 * n * d
        size = nx + nb + m + r
        # the measurement [dq_m, dqd_m] (2n) as a function of z: x itself, or the oldest slot
        Cm = np.zeros((2 * n, size))
        start = 0 if d == 0 else nx + 2 * n * (d - 1)
        Cm[:, start : start + 2 * n] = np.eye(2 * n)
        iv = slice(nx + nb, nx + nb + m)
        zq = np.hstack([np.eye(n), np.zeros((n, n))])  # picks dq_m, dqd_m of a measurement
        zqd = np.hstack([np.zeros((n, n)), np.eye(n)])
        # task errors as maps of (z, w): e = -J dq_m, ed = -J dqd_m, edd = (V_prev - J dqd_m)/T
        errors_z = [-Jt @ zq @ Cm, -Jt @ zqd @ Cm, -Jt @ zqd @ Cm / T]
        errors_z[2][:, iv] += np.eye(m) / T
        errors_w = [-Jt @ zq, -Jt @ zqd, -Jt @ zqd / T]
        inputs = (pinv, pinv, pinv) if g.joint_premise else (np.eye(m),) * 3
        self._cache.update(
            K=K, SP=SP, KJ=KJ, U=U[:, :r], r=r, nx=nx, nb=nb, size=size, Cm=Cm, iv=iv,
            errors_z=errors_z, errors_w=errors_w, inputs=inputs, zq=zq, zqd=zqd,
        )  # fmt: skip
        return self._cache

    def voltage_rows(self, scale: float = 1.0) -> tuple[FloatArray, FloatArray]:
        """``(Fz, Fw)``: the commanded voltage ``v = Fz z + Fw w`` (the premise's learned gains
        multiplied by ``scale``)."""
        p, g = self._parts(), self.gains
        ez, ew = p["errors_z"], p["errors_w"]
        KJ, SP, Cm = p["KJ"], p["SP"], p["Cm"]
        law = -(g.kp * KJ + g.k_null * SP) @ p["zq"] - (g.kd * KJ + g.d_null * SP) @ p["zqd"]
        Fz = law @ Cm
        Fw = law.copy()
        if p["r"]:
            Fz[:, p["size"] - p["r"] :] += p["U"]
        if self.premise is not None and scale != 0.0:
            for j in range(3):
                Gj = scale * np.diag(self.premise[:, j]) @ p["inputs"][j]
                Fz = Fz + Gj @ ez[j]
                Fw = Fw + Gj @ ew[j]
        return Fz, Fw

    def s_rows(self) -> tuple[FloatArray, FloatArray]:
        """``(Sz, Sw)``: the adaptation's error ``s = Sz z + Sw w``."""
        p, g = self._parts(), self.gains
        ez, ew, K = p["errors_z"], p["errors_w"], p["K"]
        Sz = K @ (ez[2] + g.kd * ez[1] + g.kp * ez[0])
        Sw = K @ (ew[2] + g.kd * ew[1] + g.kp * ew[0])
        return Sz, Sw

    def input_rows(self, j: int) -> tuple[FloatArray, FloatArray]:
        """The estimator's input j (0: e, 1: ed, 2: edd) per joint, ``u_j = Uz z + Uw w`` (n
        rows; the task coordinates themselves for a task premise)."""
        p = self._parts()
        return p["inputs"][j] @ p["errors_z"][j], p["inputs"][j] @ p["errors_w"][j]

    def matrix(self, scale: float = 1.0) -> FloatArray:
        """M of ``z+ = M z + N w`` (the premise's learned gains multiplied by ``scale``)."""
        p, n = self._parts(), self.n
        nx, size, r = p["nx"], p["size"], p["r"]
        Fz, _ = self.voltage_rows(scale)
        M = self.Bd @ Fz
        M[:, :nx] += self.Ad
        M = np.vstack([M, np.zeros((size - nx, size))])
        d = self.gains.delay
        if d:  # the delay line: the newest slot takes [dq, dqd], the others shift
            M[nx : nx + 2 * n, : 2 * n] = np.eye(2 * n)
            for k in range(1, d):
                M[nx + 2 * n * k : nx + 2 * n * (k + 1), nx + 2 * n * (k - 1) : nx + 2 * n * k] = (
                    np.eye(2 * n)
                )
        M[p["iv"]] = self.Jt @ p["zqd"] @ p["Cm"]
        if r:
            Sz, _ = self.s_rows()
            M[size - r :] = self.gains.alpha * self.w2 * p["U"].T @ Sz
            M[size - r :, size - r :] += np.eye(r)
        return M

    def noise_input(self, scale: float = 1.0) -> FloatArray:
        """N of ``z+ = M z + N w``: how measurement noise ``w = [w_q, w_qd]`` (added to what the
        controller measures at this tick) moves the state."""
        p, n = self._parts(), self.n
        nx, size, r = p["nx"], p["size"], p["r"]
        _, Fw = self.voltage_rows(scale)
        N = np.zeros((size, 2 * n))
        N[:nx] = self.Bd @ Fw
        N[p["iv"]] = self.Jt @ p["zqd"]
        if r:
            _, Sw = self.s_rows()
            N[size - r :] = self.gains.alpha * self.w2 * p["U"].T @ Sw
        return N

    def radius(self, scale: float = 1.0) -> float:
        """The spectral radius of :meth:`matrix`."""
        return spectral_radius(self.matrix(scale))


def stability_scale(model: LoopModel, cap: float = 64.0, steps: int = 24) -> float:
    """The factor by which the learned premise gains may grow before the loop does: the
    smallest ``c >= 0`` with ``radius(c) > 1`` (0: it grows already without them, ``inf``: not
    up to ``cap``), by doubling then bisection."""
    if model.radius(0.0) > 1.0:
        return 0.0
    if model.premise is None or not np.any(model.premise):
        return float("inf")
    lo, hi = 0.0, 1.0
    while model.radius(hi) <= 1.0:
        if hi >= cap:
            return float("inf")
        lo, hi = hi, 2.0 * hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if model.radius(mid) > 1.0:
            hi = mid
        else:
            lo = mid
    return hi
