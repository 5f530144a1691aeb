"""The linearised loop at the start and along the path: spectral radii, gravity, the delay.

Each configuration is checked with the loop model of :mod:`voltarm.analysis.loop_model`: the
estimator frozen (``alpha = 0``, f a constant input; the verdict's first number), with its
adaptation linearised at the centre of the sets (``w2 = 1/8``) and in its worst case (``w2 = 1``,
one rule firing alone). The sensor's delay is in every one of them (``z^-d``).

``rho < 1`` means the loop decays at that configuration, ``rho > 1`` that a run will chatter
or diverge, ``rho = 1`` (to 1e-9) that it drifts (e.g. the undamped null space of a redundant
arm). Saturation is not linear; the check refuses a configuration where holding the arm
against gravity takes more than a motor's voltage range, and finds one ``at risk`` where it
leaves less than ``HEADROOM_MIN`` of it.

Per joint, the same loop is formed for that joint alone (the others held, the law's diagonal
entry ``(Sigma Jh^+ J)_ii``), which gives the joint's own radius and the time constant of its
velocity loop, ``tau_v = 1 / (k_ii kd b_i + 1 / tau_m,i)`` with ``b_i`` the joint's acceleration
per volt and ``tau_m,i`` its back-EMF time constant: a ``tau_v`` of a few sampling periods or less
means the voltage loop is faster than the sampling allows.

What the other parts of the check add (the rehearsal's learned premise, noise, the null-space
posture, the integrator, the first tick) is in :mod:`voltarm.analysis.assess`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.analysis.loop_model import (
    LoopGains,
    LoopModel,
    equilibrium,
    law_matrices,
    linearise_plant,
    spectral_radius,
)
from voltarm.robot import Robot, Task

__all__ = [
    "HEADROOM_MIN",
    "MARGINAL",
    "SINGULAR",
    "JointLoop",
    "LoopCheck",
    "LoopGains",
    "check_at",
    "closed_loop_matrix",
    "configuration_findings",
    "equilibrium",
    "linearise_plant",
    "spectral_radius",
]

FloatArray = np.ndarray

#: Radius within which a loop counts as marginal (neither decaying nor growing).
MARGINAL = 1e-9
#: Share of the amplifier's range that must be left after holding the arm against gravity.
HEADROOM_MIN = 0.2
#: Relative smallest singular value below which the task Jacobian counts as singular.
SINGULAR = 1e-9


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
        rho_frozen: Spectral radius of the whole loop with the estimator frozen (``alpha = 0``).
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

    @property
    def where(self) -> str:
        """``at the start`` or ``on the path at t = ...``."""
        return "at the start" if self.time is None else f"on the path at t = {self.time:.3g} s"


def closed_loop_matrix(
    Ad: FloatArray, Bd: FloatArray, Jt: FloatArray, T: float, gains: LoopGains, w2: float
) -> FloatArray:
    """The linear closed loop ``z+ = M z`` (:class:`~voltarm.analysis.loop_model.LoopModel`
    with equal consequents)."""
    return LoopModel(Ad, Bd, Jt, T, gains, w2).matrix()


def _joint_loops(
    robot: Robot, A: FloatArray, B: FloatArray, Ad: FloatArray, Bd: FloatArray, Jt: FloatArray,
    T: float, gains: LoopGains,
) -> tuple[JointLoop, ...]:  # fmt: skip
    """Each joint alone with the estimator frozen (the delay included)."""
    n = robot.nv
    K, SP, _ = law_matrices(Jt, gains)
    KJ = K @ Jt
    d = gains.delay
    out = []
    for i, name in enumerate(robot.joint_names):
        idx = [i, n + i, 2 * n + i]
        ad = Ad[np.ix_(idx, idx)]
        bd = Bd[idx, i]
        k = KJ[i, i]
        kv = np.array([-gains.kp * k - gains.k_null * SP[i, i],
                       -gains.kd * k - gains.d_null * SP[i, i]])  # fmt: skip
        # z = [dq, dqd, dI, delay line of (dq, dqd) x d]
        size = 3 + 2 * d
        M = np.zeros((size, size))
        M[:3, :3] = ad
        src = slice(0, 2) if d == 0 else slice(3 + 2 * (d - 1), 3 + 2 * d)
        M[:3, src] += np.outer(bd, kv)
        for j in range(d):
            M[3 + 2 * j : 5 + 2 * j, (0, 1) if j == 0 else slice(1 + 2 * j, 3 + 2 * j)] = np.eye(2)
        rho = spectral_radius(M)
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
    rho_frozen = LoopModel(Ad, Bd, Jt, T, gains, 0.0).radius()
    rho = LoopModel(Ad, Bd, Jt, T, gains, 1.0 / 8.0).radius()
    rho_worst = LoopModel(Ad, Bd, Jt, T, gains, 1.0).radius()
    joints = _joint_loops(robot, A, B, Ad, Bd, Jt, T, gains)
    return LoopCheck(q, time, rho_frozen, rho, rho_worst, joints, holding, v_max, sigma_min)


def _hint(estimator: bool, auto: bool, delay: int) -> str:
    """What to do about a loop that grows."""
    if auto:
        gains = "kp, kd and alpha" if estimator else "the gains"
        hint = (f"the rule of gains: auto found no bandwidth at which it decays; set {gains} "
                "lower by hand, or look at the motors and the task")  # fmt: skip
    else:
        hint = ("lower kd and kp" if estimator else "lower the gains") + (
            ", or use controller.gains: auto")  # fmt: skip
    if delay:
        hint += f" (the sensor's delay of {delay} ticks is in this loop)"
    return hint


def configuration_findings(
    robot: Robot, checks: Sequence[LoopCheck], gains: LoopGains | None, auto: bool,
    delay: int | None = None,
) -> list[tuple[str, str, str]]:  # fmt: skip
    """What the configurations say: ``(level, topic, sentence)`` per finding, worst first.

    Levels: ``unstable`` (a singular Jacobian, gravity beyond a motor's range, or the frozen
    loop grows), ``at risk`` (the adaptation linearised at the centre of its sets grows, or
    gravity leaves less than :data:`HEADROOM_MIN` of a motor's range), ``marginal``.

    Args:
        gains: The paper's controller's numbers; None for a baseline (no estimator: the
            checks' three radii are its law's one), whose sensor delay is ``delay``.
    """
    out: list[tuple[str, str, str]] = []
    estimator = gains is not None
    hint = _hint(estimator, auto, gains.delay if gains is not None else int(delay or 0))
    singular = [c for c in checks if not np.isfinite(c.rho_frozen)]
    if singular:
        c = singular[0]
        out.append(("unstable", "singular", (
            f"the task Jacobian is singular {c.where} (smallest singular value {c.sigma_min:.3g}): "
            "the law's Jh^-1 does not exist there; start elsewhere (robot.initial), choose a task "
            "frame off the joint axes, or use controller.inverse: dls with a damping"
        )))  # fmt: skip
        return out
    weakest = min(checks, key=lambda c: c.headroom)
    ratio = np.abs(weakest.holding) / weakest.v_max
    i_weak = int(np.argmax(ratio))
    gravity = (
        f"gravity: joint {robot.joint_names[i_weak]!r} needs {abs(weakest.holding[i_weak]):.3g} "
        f"V to hold the arm {weakest.where} ({100 * ratio[i_weak]:.0f} % of its v_max = "
        f"{weakest.v_max[i_weak]:g} V)"
    )
    if ratio[i_weak] >= 1.0:
        out.append(("unstable", "gravity", (
            f"{gravity}: the motor cannot hold it; give a motor table with more torque at the "
            "joint (a smaller gear ratio r, a larger Km or v_max)"
        )))  # fmt: skip
    worst = max(checks, key=lambda c: c.rho_frozen)
    if worst.rho_frozen > 1.0 + MARGINAL:
        bad = [j.name for j in worst.joints if j.rho > 1.0 + MARGINAL]
        fast = [j.name for j in worst.joints if j.ratio < 2.0]
        detail = ""
        if bad:
            detail = f"; unstable on its own: {', '.join(bad)}"
        elif fast:
            detail = f"; velocity loop faster than 2 T on {', '.join(fast)}"
        which = (
            "with the estimator frozen the linearised loop" if estimator else "the linearised loop"
        )
        out.append(("unstable", "frozen", (
            f"{which} grows {worst.where} (spectral radius {worst.rho_frozen:.6f} > 1){detail}: "
            f"{hint}"
        )))  # fmt: skip
    adaptive = max(checks, key=lambda c: c.rho)
    if adaptive.rho > 1.0 + MARGINAL and worst.rho_frozen <= 1.0 + MARGINAL:
        out.append(("at risk", "adaptive", (
            f"with the estimator frozen every configuration decays (largest spectral radius "
            f"{worst.rho_frozen:.6f}), but with the adaptation linearised at the centre of its "
            f"sets the loop grows {adaptive.where} (spectral radius {adaptive.rho:.6f}): the "
            "estimator may still settle, by learning a feedback through its premise, or the run "
            "may chatter and diverge; a lower alpha removes the doubt"
        )))  # fmt: skip
    if 0.0 <= weakest.headroom < HEADROOM_MIN:
        out.append(("at risk", "gravity", (
            f"{gravity}: less than {100 * HEADROOM_MIN:.0f} % of its range is left to move it, "
            "so the loop may saturate; a motor table with more torque at the joint removes the "
            "doubt"
        )))  # fmt: skip
    if 1.0 - MARGINAL < worst.rho_frozen <= 1.0 + MARGINAL:
        out.append(("marginal", "marginal", (
            f"the linearised loop is marginal {worst.where} (spectral radius "
            f"{worst.rho_frozen:.9f}): a mode neither decays nor grows, e.g. the self-motion of "
            "a redundant arm without a posture (controller.null_space.gain), or a joint the task "
            "does not see"
        )))  # fmt: skip
    return out
