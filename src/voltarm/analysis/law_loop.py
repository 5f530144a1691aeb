"""The sampled-data closed loop of a baseline controller, linearised at one configuration.

At a configuration ``q`` (at rest, gravity held by the equilibrium current, the path frozen
there) every baseline's law is a linear feedback of the measurement ``xm = [dq_m, dqd_m]`` (the
state of d ticks ago, with the sensor's delay) with a memory ``c`` of its own:

    v  = Cx xm + Cc c
    c+ = Ac c + Bx xm

- task PD, and the sliding mode inside its boundary layer: no memory,
  ``v = -(kp K J + k_null Sigma P) dq_m - (kd K J + d_null Sigma P) dqd_m`` with
  ``K = Sigma Jh^+`` (:func:`task_feedback`; the sliding mode's ``kd = lam + eta``,
  ``kp = lam eta``, ``eta = K / phi``);
- the joint PID: its integral;
- the computed voltage: its previous current reference (the ``L dI_ref / dt`` of its voltage).

Each controller module writes its own :class:`LinearLaw` (``loop_law`` of the controller). With
the plant ``x+ = Ad x + Bd v`` of :func:`voltarm.analysis.loop_model.linearise_plant` the closed
loop's state is ``z = [dq, dqd, dI, delay line (2 n d), c]`` (:func:`law_matrix`). The paper's
controller has its own model, with the estimator (:mod:`voltarm.analysis.loop_model`); for task
PD, whose law is the paper's with ``f = 0``, the two give the same radius
(``tests/test_baselines.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.analysis.loop_model import (
    LoopGains,
    equilibrium,
    law_matrices,
    linearise_plant,
    spectral_radius,
)
from voltarm.analysis.posture import IdealMode
from voltarm.analysis.stability import SINGULAR, JointLoop, LoopCheck
from voltarm.robot import Robot, Task

FloatArray = np.ndarray


@dataclass(frozen=True)
class LinearLaw:
    """A law linearised at one configuration: ``v = Cx xm + Cc c``, ``c+ = Ac c + Bx xm``.

    Attributes:
        Cx: (n, 2n), the feedback of the measurement ``[dq_m, dqd_m]`` [V/rad, V s/rad].
        Cc: (n, nc), of the law's memory. Ac: (nc, nc). Bx: (nc, 2n).
    """

    Cx: FloatArray
    Cc: FloatArray
    Ac: FloatArray
    Bx: FloatArray

    @classmethod
    def static(cls, Cx: FloatArray) -> LinearLaw:
        """A law without memory."""
        n = Cx.shape[0]
        return cls(Cx, np.zeros((n, 0)), np.zeros((0, 0)), np.zeros((0, 2 * n)))

    @property
    def static_gain(self) -> FloatArray:
        """The feedback once the memory has settled, ``Cx + Cc (I - Ac)^-1 Bx`` (``Cx`` when
        the memory integrates, ``Ac`` with an eigenvalue 1)."""
        nc = self.Ac.shape[0]
        if nc == 0:
            return self.Cx
        lead = np.eye(nc) - self.Ac
        if np.linalg.cond(lead) > 1e12:
            return self.Cx
        return self.Cx + self.Cc @ np.linalg.solve(lead, self.Bx)


#: A law linearised at a configuration: ``(q, Jt) -> LinearLaw``.
LawAt = Callable[[FloatArray, FloatArray], LinearLaw]


def task_feedback(Jt: FloatArray, gains: LoopGains) -> LinearLaw:
    """The task-space PD voltage law with the voltage scale and the null-space posture,
    ``v = Sigma Jh^+ (A_d + kd ed + kp e) + Sigma P (k_null (q_p - q) - d_null qd)``, at the
    Jacobian ``Jt`` (``e = -J dq_m``, ``ed = -J dqd_m``)."""
    K, SP, _ = law_matrices(Jt, gains)
    KJ = K @ Jt
    Cx = np.hstack([-(gains.kp * KJ + gains.k_null * SP), -(gains.kd * KJ + gains.d_null * SP)])
    return LinearLaw.static(Cx)


def law_matrix(Ad: FloatArray, Bd: FloatArray, law: LinearLaw, delay: int) -> FloatArray:
    """M of the closed loop ``z+ = M z`` (see the module docstring)."""
    nx = Ad.shape[0]
    n = nx // 3
    nb = 2 * n * delay
    nc = law.Ac.shape[0]
    size = nx + nb + nc
    Cm = np.zeros((2 * n, size))
    start = 0 if delay == 0 else nx + 2 * n * (delay - 1)
    Cm[:, start : start + 2 * n] = np.eye(2 * n)
    ic = slice(nx + nb, size)
    Fz = law.Cx @ Cm
    Fz[:, ic] += law.Cc
    M = np.zeros((size, size))
    M[:nx] = Bd @ Fz
    M[:nx, :nx] += Ad
    if delay:  # the newest slot takes [dq, dqd], the others shift
        M[nx : nx + 2 * n, : 2 * n] = np.eye(2 * n)
        for k in range(1, delay):
            M[nx + 2 * n * k : nx + 2 * n * (k + 1), nx + 2 * n * (k - 1) : nx + 2 * n * k] = (
                np.eye(2 * n)
            )
    M[ic] = law.Bx @ Cm
    M[ic, ic] += law.Ac
    return M


def law_radius(Ad: FloatArray, Bd: FloatArray, law: LinearLaw, delay: int) -> float:
    """The spectral radius of :func:`law_matrix`."""
    return spectral_radius(law_matrix(Ad, Bd, law, delay))


def _joint_loops(
    robot: Robot, A: FloatArray, B: FloatArray, Ad: FloatArray, Bd: FloatArray, T: float,
    law: LinearLaw, delay: int,
) -> tuple[JointLoop, ...]:  # fmt: skip
    """Each joint alone (the others held; its own memory when the law keeps one per joint)."""
    n = robot.nv
    per_joint = law.Ac.shape[0] == n
    static = law.static_gain
    out = []
    for i, name in enumerate(robot.joint_names):
        idx = [i, n + i, 2 * n + i]
        cols = [i, n + i]
        sub = LinearLaw(
            law.Cx[np.ix_([i], cols)],
            law.Cc[np.ix_([i], [i])] if per_joint else np.zeros((1, 0)),
            law.Ac[np.ix_([i], [i])] if per_joint else np.zeros((0, 0)),
            law.Bx[np.ix_([i], cols)] if per_joint else np.zeros((0, 2)),
        )
        rho = law_radius(Ad[np.ix_(idx, idx)], Bd[np.ix_(idx, [i])], sub, delay)
        # velocity loop with the current in quasi-steady state and the memory settled
        a_qi, a_iq = A[n + i, 2 * n + i], A[2 * n + i, n + i]
        a_ii, b_i = A[2 * n + i, 2 * n + i], B[2 * n + i, i]
        accel_per_volt = -a_qi * b_i / a_ii
        back_emf = -(A[n + i, n + i] - a_qi * a_iq / a_ii)
        rate = -static[i, n + i] * accel_per_volt + back_emf
        tau_v = 1.0 / rate if rate > 0 else float("inf")
        out.append(JointLoop(name, rho, tau_v, tau_v / T))
    return tuple(out)


@dataclass(frozen=True)
class LawModel:
    """A baseline's law as the check models it (no estimator).

    Attributes:
        controller: The registered name.
        law_at: The law linearised at a configuration, ``(q, Jt) -> LinearLaw``.
        crossover: The velocity loop's crossover rate [1/s] (the phase the delays cost there).
        delay: The sensor's delay [ticks].
        task_inverse: The law inverts the task Jacobian (a singular one is ``unstable``).
        ideal: The law for the null-space check of a redundant arm
            (:func:`voltarm.analysis.posture.ideal_motion`); None: the law has no null space.
        ideal_mode: ``feedback`` (the law without an estimator) or ``model`` (the nominal
            model cancelled: the computed voltage).
        summary: How the law is modelled, one line.
        not_modelled: What of this law the linear model leaves out.
        saturated: For a law with a saturating feedback (the sliding mode's switching term),
            the law with it saturated (a constant): when ``law_at``'s loop grows and this one
            does not, the loop chatters between the saturation's limits rather than diverging.
        findings: What the check says of this law whatever the configuration, as
            ``(level, topic, sentence)`` (the sign law's chattering).
    """

    controller: str
    law_at: LawAt
    crossover: float
    delay: int = 0
    task_inverse: bool = True
    ideal: LoopGains | None = None
    ideal_mode: IdealMode = "feedback"
    summary: str = ""
    not_modelled: tuple[str, ...] = ()
    saturated: LawAt | None = None
    findings: tuple[tuple[str, str, str], ...] = ()


def saturated_radius(
    robot: Robot, motors: MotorBank, task: Task, T: float, q: FloatArray, model: LawModel
) -> float:
    """The radius of the law's loop with its saturating feedback saturated
    (:attr:`LawModel.saturated`) at q; nan without one."""
    if model.saturated is None:
        return float("nan")
    _, _, Ad, Bd = linearise_plant(robot, motors, np.asarray(q, dtype=float), T)
    _, _, Jt = task.kinematics(np.asarray(q, dtype=float))
    return law_radius(Ad, Bd, model.saturated(np.asarray(q, dtype=float), np.array(Jt)),
                      model.delay)  # fmt: skip


def check_law_at(
    robot: Robot, motors: MotorBank, task: Task, T: float, q: FloatArray, model: LawModel,
    time: float | None = None,
    plant: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None,
) -> LoopCheck:  # fmt: skip
    """The linearised loop of a baseline at one configuration (its radius in all three of the
    check's numbers: there is no estimator)."""
    q = np.asarray(q, dtype=float)
    A, B, Ad, Bd = plant if plant is not None else linearise_plant(robot, motors, q, T)
    _, _, Jt = task.kinematics(q)
    Jt = np.array(Jt)
    _, holding = equilibrium(robot, motors, q)
    v_max = np.asarray(motors.v_max, dtype=float)
    sigma_min = float(np.linalg.svd(Jt, compute_uv=False)[-1])
    damped = model.ideal is not None and model.ideal.damping > 0.0 and not model.ideal.exact
    if (
        model.task_inverse
        and not damped
        and sigma_min <= SINGULAR * max(1.0, float(np.abs(Jt).max()))
    ):
        inf = float("inf")
        return LoopCheck(q, time, inf, inf, inf, (), holding, v_max, sigma_min)
    law = model.law_at(q, Jt)
    rho = law_radius(Ad, Bd, law, model.delay)
    joints = _joint_loops(robot, A, B, Ad, Bd, T, law, model.delay)
    return LoopCheck(q, time, rho, rho, rho, joints, holding, v_max, sigma_min)
