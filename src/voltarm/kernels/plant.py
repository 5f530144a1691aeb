"""The compiled plant: the electric arm's derivative, RK4 and one sampling period (numba).

The electrically driven arm of ``docs/model.md``: the drive's torque on the joints, one
articulated-body algorithm (:func:`voltarm.kernels.rigid_body.aba_into`, the rotors as
armature) for ``qdd`` and the armature circuits' ``dI/dt``; classic RK4 with the circuit input
held; and the sampling period of the compiled plant and the compiled loop: the amplifier
(:mod:`voltarm.kernels.amplifier`), RK4, the state's checks. The drive's coefficients travel as
a :class:`Drive` (built by :meth:`voltarm.plants.ElectricModel.drive`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from voltarm.kernels import bristle
from voltarm.kernels.amplifier import amplifier_into
from voltarm.kernels.jit import no_alloc_inline, no_alloc_inner
from voltarm.kernels.rigid_body import Workspace, aba_into, workspace
from voltarm.kernels.tree import Tree
from voltarm.status import Status

#: Velocity scale of the smooth Coulomb friction ``F_c tanh(qd / eps)`` [rad/s or m/s]. The one
#: definition (compiled into the kernels; :class:`voltarm.plants.ElectricModel` re-exports it).
FRICTION_EPS = 1e-3
#: A joint is outside its limits when it passes them by more than this [rad or m]. The one
#: definition, like :data:`FRICTION_EPS`.
LIMIT_TOLERANCE = 1e-9

# The status codes the kernels return, as plain integers (numba freezes them at compile time).
_OK = int(Status.OK)
_NON_FINITE_STATE = int(Status.NON_FINITE_STATE)
_JOINT_LIMIT = int(Status.JOINT_LIMIT)
_OVERHEATED = int(Status.OVERHEATED)


class Drive(NamedTuple):
    """Per-joint coefficients of the drive: motor circuit, rotor damping and joint friction, as
    the kernels take them (built by :meth:`voltarm.plants.ElectricModel.drive`; docs/model.md).

    Attributes:
        km_r: ``Km / r`` [N m/A]. b_r2: ``B / r^2`` [N m s/rad]. kb_r: ``Kb / r`` [V s/rad].
        res: ``R`` [ohm]. inv_l: ``1 / L`` [1/H]. fv: viscous friction [N m s/rad].
        fc: Coulomb friction [N m], smoothed with :data:`FRICTION_EPS`.
        flags: ``[thermal, limited, cogging, lugre, housing]`` (0 or 1): the motors heat (the
            winding temperatures follow ``[q, qd, I]`` in the state); the drive's limits apply;
            the motors cog; LuGre friction acts (the bristle deflections come last in the
            state); the windings heat a housing (its temperatures follow the windings').
        tempcoef: [1/K]. reftemp: [°C]. ambient: [°C]. inv_c: ``1 / C`` [K/J].
        inv_tau: ``1 / (resistance C)`` [1/s] of the thermal node. t_stop: the temperature
            that stops the run [°C] (``inf``: none).
        tau_r: the torque limit at the joint, ``torque / r`` [N m]. i_max: [A].
        di_max: [A/s] (``inf``: no limit).
        cog_r: the cogging amplitude at the joint, ``amplitude / r`` [N m]. cog_k: ``poles /
            r`` [1/rad]. cog_phase: [rad].
        inv_r: ``1 / r``, motor speed per joint speed. lg_s0, lg_s1, lg_fc, lg_fs, lg_vs: the
            LuGre stiffness [N m/rad], damping [N m s/rad], Coulomb and static torques [N m]
            and Stribeck speed [rad/s], at the motor shaft.
        hs_in: ``1 / (resistance C_h)`` [1/s]: the housing's warming per kelvin the winding is
            above it. hs_out: ``1 / (housing_resistance C_h)`` [1/s]: its cooling (two nodes).
    """

    km_r: np.ndarray
    b_r2: np.ndarray
    kb_r: np.ndarray
    res: np.ndarray
    inv_l: np.ndarray
    fv: np.ndarray
    fc: np.ndarray
    flags: np.ndarray
    tempcoef: np.ndarray
    reftemp: np.ndarray
    ambient: np.ndarray
    inv_c: np.ndarray
    inv_tau: np.ndarray
    t_stop: np.ndarray
    tau_r: np.ndarray
    i_max: np.ndarray
    di_max: np.ndarray
    cog_r: np.ndarray
    cog_k: np.ndarray
    cog_phase: np.ndarray
    inv_r: np.ndarray
    lg_s0: np.ndarray
    lg_s1: np.ndarray
    lg_fc: np.ndarray
    lg_fs: np.ndarray
    lg_vs: np.ndarray
    hs_in: np.ndarray
    hs_out: np.ndarray


@no_alloc_inline
def extra_blocks(x: np.ndarray, n: int, drive: Drive) -> tuple[bool, int, int]:  # pragma: no cover
    """Whether x holds the winding temperatures (at ``3 n``), where the housings' start and
    where the bristle deflections start (``-1``: not in x). A ``3 n`` state (the linearised
    loop's) has none: the resistance is ``R`` and no LuGre friction acts."""
    thermal = drive.flags[0] != 0 and x.shape[0] >= 4 * n
    housing = -1
    start = 3 * n + (n if thermal else 0)
    if thermal and drive.flags[4] != 0 and x.shape[0] >= 5 * n:
        housing = 4 * n
        start = 5 * n
    if drive.flags[3] != 0 and x.shape[0] >= start + n:
        return thermal, housing, start
    return thermal, housing, -1


@no_alloc_inline
def electric_derivative_into(
    x: np.ndarray,
    u: np.ndarray,
    tree: Tree,
    drive: Drive,
    ws: Workspace,
    out: np.ndarray,
    h_mean: float = 0.0,
) -> None:  # pragma: no cover - compiled
    """``out = xdot`` of the electric arm for the circuit input ``u = v - phi`` (docs/model.md).
    The friction is ``fv qd + fc tanh(qd / FRICTION_EPS)``, as
    :meth:`voltarm.plants.ElectricModel.friction`. With the temperatures in x, the
    resistance is the hot winding's and ``out[3 n:4 n]`` the temperature's rate
    (:func:`extra_blocks`); with ``flags[1]`` the drive's limits
    bound the torque ``Km I``, the current and its rate (:meth:`~voltarm.plants.
    ElectricModel.current_rate`); with ``flags[2]`` the cogging torque adds to the joints'.
    With the bristle deflections in x, the LuGre torque is the mean over a step of
    ``h_mean`` from x's deflection at x's speed (:func:`voltarm.kernels.bristle.mean_torque`)
    and the deflection's rate is 0 (:func:`rk4_into` advances it after the step); with
    ``h_mean = 0`` the torque is the instantaneous one and the rate ``dz/dt``."""
    n = u.shape[0]
    tau = ws.tau
    thermal, hoff, zoff = extra_blocks(x, n, drive)
    limited = drive.flags[1] != 0
    cogging = drive.flags[2] != 0
    for k in range(n):
        w = x[n + k]
        current = x[2 * n + k]
        friction = drive.fv[k] * w
        if drive.fc[k] != 0.0:
            friction += drive.fc[k] * np.tanh(w / FRICTION_EPS)
        res = drive.res[k]
        if thermal:
            temp = x[3 * n + k]
            res = res * (1.0 + drive.tempcoef[k] * (temp - drive.reftemp[k]))
            sink = drive.ambient[k] if hoff < 0 else x[hoff + k]  # the housing, with two nodes
            out[3 * n + k] = (res * current * current * drive.inv_c[k]
                              - (temp - sink) * drive.inv_tau[k])  # fmt: skip
            if hoff >= 0:
                out[hoff + k] = ((temp - sink) * drive.hs_in[k]
                                 - (sink - drive.ambient[k]) * drive.hs_out[k])  # fmt: skip
        out[k] = w
        di = (u[k] - res * current - drive.kb_r[k] * w) * drive.inv_l[k]
        if limited:
            drive_torque = min(max(drive.km_r[k] * current, -drive.tau_r[k]), drive.tau_r[k])
            tau[k] = drive_torque - drive.b_r2[k] * w - friction
            di = min(max(di, -drive.di_max[k]), drive.di_max[k])
            if (current >= drive.i_max[k] and di > 0.0) or (
                current <= -drive.i_max[k] and di < 0.0
            ):
                di = 0.0
        else:
            tau[k] = drive.km_r[k] * current - drive.b_r2[k] * w - friction
        if cogging:
            tau[k] += drive.cog_r[k] * np.sin(drive.cog_k[k] * x[k] + drive.cog_phase[k])
        if zoff >= 0:
            _lugre_into(x, k, zoff, h_mean, drive, tau, out)
        out[2 * n + k] = di
    aba_into(x, tau, tree, ws, out)


@no_alloc_inline
def _lugre_into(
    x: np.ndarray, k: int, zoff: int, h_mean: float, drive: Drive, tau: np.ndarray,
    out: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """Joint k's LuGre torque off ``tau[k]`` (its motor torque over ``r``) and its deflection's
    rate into ``out`` (0 over a step: :func:`rk4_into` advances it)."""
    z = x[zoff + k]
    w = x[tau.shape[0] + k] * drive.inv_r[k]  # the motor's speed
    s0, fc, fs, vs = drive.lg_s0[k], drive.lg_fc[k], drive.lg_fs[k], drive.lg_vs[k]
    tau[k] -= bristle.mean_torque(z, w, h_mean, s0, drive.lg_s1[k], fc, fs, vs) * drive.inv_r[k]
    out[zoff + k] = 0.0 if h_mean > 0.0 else bristle.rate(z, w, s0, fc, fs, vs)


@no_alloc_inline
def rk4_into(
    y: np.ndarray,
    u: np.ndarray,
    h: float,
    substeps: int,
    tree: Tree,
    drive: Drive,
    ws: Workspace,
) -> None:  # pragma: no cover - compiled
    """Advance y in place by ``substeps`` classic RK4 steps of length h, u held; with the
    drive's limits, each step ends with the currents within the current limit (the drive's
    current loop does not let one overshoot, as RK4's last stage would by up to h dI/dt).
    The bristle deflections (LuGre) are held through the stages, whose friction is the
    step's mean at each stage's speed, and advance after the step at its mean speed
    (:mod:`voltarm.actuators.lugre`)."""
    m = y.shape[0]
    n = u.shape[0]
    _, _, zoff = extra_blocks(y, n, drive)
    stage = ws.stage[:m]  # the workspace's arrays hold the longest state: x's length of them
    k1, k2, k3, k4 = ws.k[0, :m], ws.k[1, :m], ws.k[2, :m], ws.k[3, :m]
    half = 0.5 * h
    sixth = h / 6.0
    for _ in range(substeps):
        for i in range(m):
            stage[i] = y[i]
        for s in range(4):  # one call site: numba inlines the derivative once, not four times
            slope = ws.k[s, :m]
            electric_derivative_into(stage, u, tree, drive, ws, slope, h)
            if s < 3:
                c = h if s == 2 else half
                for i in range(m):
                    stage[i] = y[i] + c * slope[i]
        for i in range(m):
            y[i] += sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        if zoff >= 0:  # the bristles, at the step's mean motor speed (its dq / h)
            for i in range(n):
                w = (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) / 6.0 * drive.inv_r[i]
                y[zoff + i] = bristle.advance(y[zoff + i], w, h, drive.lg_s0[i], drive.lg_fc[i],
                                              drive.lg_fs[i], drive.lg_vs[i])  # fmt: skip
        if drive.flags[1] != 0:  # the drive's current limit holds, step by step
            for i in range(n):
                y[2 * n + i] = min(max(y[2 * n + i], -drive.i_max[i]), drive.i_max[i])


@njit(cache=True, error_model="numpy")
def rk4(
    x: np.ndarray, u: np.ndarray, h: float, substeps: int, tree: tuple, drive: tuple
) -> np.ndarray:  # pragma: no cover - compiled
    """``substeps`` classic RK4 steps of length h from x with the circuit input u held."""
    y = x.copy()
    rk4_into(y, u, h, substeps, Tree(*tree), Drive(*drive), workspace(u.shape[0]))
    return y


@no_alloc_inner
def advance_period_into(
    y: np.ndarray,
    v: np.ndarray,
    phi: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    h: float,
    substeps: int,
    tree: Tree,
    drive: Drive,
    ws: Workspace,
) -> int:  # pragma: no cover - compiled
    """One sampling period, in place: the circuit sees the applied voltage ``v`` (after
    :func:`amplifier_into`) minus ``phi``, RK4 advances y; then y is checked.

    Returns:
        A :class:`voltarm.status.Status` code: ``OK``, ``NON_FINITE_STATE``, ``JOINT_LIMIT``
        (a joint outside ``[lower, upper]`` by more than :data:`LIMIT_TOLERANCE`) or
        ``OVERHEATED`` (a winding above the drive's ``t_stop``).
    """
    n = v.shape[0]
    u = ws.u_in
    for k in range(n):
        u[k] = v[k] - phi[k]
    rk4_into(y, u, h, substeps, tree, drive, ws)
    for k in range(y.shape[0]):
        if not np.isfinite(y[k]):
            return _NON_FINITE_STATE
    for k in range(n):
        if y[k] < lower[k] - LIMIT_TOLERANCE or y[k] > upper[k] + LIMIT_TOLERANCE:
            return _JOINT_LIMIT
    thermal, _, _ = extra_blocks(y, n, drive)
    if thermal:
        for k in range(n):
            if y[3 * n + k] > drive.t_stop[k]:
                return _OVERHEATED
    return _OK


@njit(cache=True, error_model="numpy")
def advance_period(
    x: np.ndarray,
    v: np.ndarray,
    phi: np.ndarray,
    v_max: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    h: float,
    substeps: int,
    tree: tuple,
    drive: tuple,
) -> tuple[np.ndarray, int]:  # pragma: no cover - compiled
    """The amplifier, then :func:`advance_period_into` on a copy of x: the new state and the
    status (the compiled plant's :meth:`~voltarm.plants.CompiledArm.advance`)."""
    applied = np.empty(v.shape[0])
    amplifier_into(v, v_max, applied)
    y = x.copy()
    status = advance_period_into(y, applied, phi, lower, upper, h, substeps, Tree(*tree),
                         Drive(*drive), workspace(v.shape[0]))  # fmt: skip
    return y, status
