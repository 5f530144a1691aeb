"""Where the joints of a redundant arm go: the ideal closed loop along the whole path.

The inverse-kinematics check of the path (:func:`voltarm.robot.reach.check_path`) follows the
path with the smallest joint motion from one instant to the next; the controller does not: its
joint motion in the null space of the task comes from the posture term and from whatever of
the lumped uncertainty (gravity, back-EMF, coupling) the estimator cannot cancel there (it acts
only on the range of ``Sigma Jh^+``). So a redundant arm's joints may drift toward a limit that
the path check never saw.

This module integrates the *ideal* closed loop: the estimator learned perfectly (``s = 0``, so
the task error obeys the paper's (30), ``edd + kd ed + kp e = 0``) on the nominal model with the
current in steady state. With ``f = K phi`` (K = Sigma Jh^+) the voltage is
``v = K (a + phi) + Sigma P (k_null (q_p - q) - d_null qd)``, ``a = A_d + kd ed + kp e``, and the
plant needs ``v = S(q) qdd + h(q, qd)`` (``S = diag(r R / Km) (D + J / r^2)``, ``h`` the voltages
of Coriolis, gravity, damping and back-EMF), so ``qdd`` and ``phi`` solve

    [ S  -K ] [qdd]   [ K a + Sigma P (...) - h ]
    [ J   0 ] [phi] = [ a - Jdot qd             ]

and the joint motion is integrated over the run's duration (Euler, linearly implicit in the
velocity: the damping, back-EMF and ``kd`` terms are taken at the new velocity, so the fast
mechanical modes of a light arm do not limit the step).

The baselines have no estimator (``mode``): a task-space feedback law (task PD, the sliding mode
inside its boundary layer: ``feedback``) gives ``S qdd = K a + Sigma P (...) - h`` with the
lumped rest ``h`` uncancelled; the computed voltage (``model``) cancels the nominal model, so
``qdd = J^+ (a - Jdot qd) + P (k_null (q_p - q) - d_null qd)`` (Sigma the identity).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from voltarm.actuators import MotorBank
from voltarm.analysis.loop_model import LoopGains, law_matrices
from voltarm.robot import Robot, Task
from voltarm.trajectories import Trajectory

FloatArray = np.ndarray

#: The closed loop :func:`ideal_motion` integrates: the paper's law with its estimator learned
#: perfectly, a feedback law without one, or the nominal model cancelled.
IdealMode = Literal["estimator", "feedback", "model"]

#: A joint closer to a limit than this share of its range is ``at risk``.
LIMIT_MARGIN = 0.02


@dataclass(frozen=True)
class PostureCheck:
    """The ideal closed loop's joint motion.

    Attributes:
        joint: The joint that came closest to a limit. time: When [s].
        margin: Its distance to that limit as a share of its range (negative: beyond it).
        value, lower, upper: Its position there and its limits [rad or m].
        steps: Integration steps taken. completed: Whether it ran the whole duration (the
            linear solve can fail at a singular configuration).
    """

    joint: str
    time: float
    margin: float
    value: float
    lower: float
    upper: float
    steps: int
    completed: bool


def _bias(task: Task, q: FloatArray, qd: FloatArray, J: FloatArray) -> FloatArray:
    """``Jdot qd`` by central differences of the task Jacobian along qd (position and pose)."""
    speed = float(np.linalg.norm(qd))
    if speed == 0.0:
        return np.zeros(J.shape[0])
    h = 1e-6 / max(speed, 1e-12)
    _, _, Jp = task.kinematics(q + h * qd)
    _, _, Jm = task.kinematics(q - h * qd)
    return np.asarray((Jp - Jm) @ qd / (2.0 * h))


def ideal_motion(
    robot: Robot,
    motors: MotorBank,
    task: Task,
    trajectory: Trajectory,
    gains: LoopGains,
    q0: FloatArray,
    duration: float,
    posture: FloatArray | None = None,
    max_steps: int = 1500,
    mode: IdealMode = "estimator",
) -> PostureCheck:
    """Integrate the ideal closed loop from rest at ``q0`` and find the closest approach of any
    joint to its limits (see the module docstring).

    Args:
        robot, motors: The nominal model. task: The tracked coordinates.
        trajectory: The desired path. gains: The law's numbers (kp, kd, Sigma, inverse,
            null space). q0: The initial configuration. duration: [s].
        posture: The null-space posture (default q0).
        mode: ``estimator``: the paper's law, its estimator learned perfectly; ``feedback``: the
            law ``gains`` describes without one; ``model``: the nominal model cancelled.
    """
    q = np.array(q0, dtype=float)
    n = q.shape[0]
    qd = np.zeros(n)
    q_p = q.copy() if posture is None else np.asarray(posture, dtype=float)
    r = np.asarray(motors.r, dtype=float)
    volt = r * np.asarray(motors.R) / np.asarray(motors.Km)
    rotor = np.asarray(motors.J) / r**2
    damping = np.asarray(motors.B) / r**2
    back_emf = np.asarray(motors.Kb) / r
    lo = np.where(np.isfinite(robot.lower_limits), robot.lower_limits, -np.inf)
    hi = np.where(np.isfinite(robot.upper_limits), robot.upper_limits, np.inf)
    span = np.where(np.isfinite(hi - lo), hi - lo, np.inf)
    # the damping terms are implicit; the springs (kp = kd^2/4, k_null) explicit: stable and
    # accurate to a few per cent of their period for dt <= 1/kd
    dt = min(1.0 / max(gains.kd, 1e-9), 0.01, duration / 50.0)
    steps = min(max_steps, max(1, int(np.ceil(duration / dt))))
    dt = duration / steps
    path = trajectory.evaluate(np.arange(steps) * dt)
    with np.errstate(all="ignore"):  # an unstable self-motion ends the loop below, not a warning
        return _integrate(robot, task, gains, q, qd, q_p, volt, rotor, damping, back_emf, lo, hi,
                          span, dt, steps, path, mode)  # fmt: skip


def _integrate(
    robot: Robot, task: Task, gains: LoopGains, q: FloatArray, qd: FloatArray, q_p: FloatArray,
    volt: FloatArray, rotor: FloatArray, damping: FloatArray, back_emf: FloatArray,
    lo: FloatArray, hi: FloatArray, span: FloatArray, dt: float, steps: int, path: tuple,
    mode: str = "estimator",
) -> PostureCheck:  # fmt: skip
    """The steps of :func:`ideal_motion`."""
    n, m = q.shape[0], task.m
    model, data = robot.model, robot.model.createData()
    best = (np.inf, 0, 0.0, q[0])
    completed = True
    k = 0
    for k in range(steps + 1):
        t = k * dt
        share = np.where(np.isfinite(span), np.minimum(q - lo, hi - q) / span, np.inf)
        j = int(np.argmin(share))
        if share[j] < best[0]:
            best = (float(share[j]), j, t, float(q[j]))
        if k == steps or share[j] < 0.0:  # through the limit: that is the answer
            break
        X_d, V_d, A_d = path[0][k], path[1][k], path[2][k]
        X, R, J = task.kinematics(q)
        e, ed, _ = task.errors(X, R, J @ qd, np.zeros(m), X_d, V_d, A_d)
        a0 = np.zeros(m)  # a = a0 - kd J qd: the velocity part is taken implicitly
        a0[: len(task.rows)] = A_d[task.rows]
        a0 += gains.kd * (ed + J @ qd) + gains.kp * e
        K, SP, _ = law_matrices(J, gains)
        posture = SP @ (gains.k_null * (q_p - q))
        try:
            if mode == "model":  # qdd = qdd_ref: the model cancelled (Sigma = I, K = J^+)
                A = np.eye(n) / dt + gains.kd * K @ J + gains.d_null * SP
                qd = np.linalg.solve(A, K @ (a0 - _bias(task, q, qd, J)) + posture + qd / dt)
            else:
                qd = _voltage_step(model, data, J, K, SP, gains, q, qd, a0, posture, volt, rotor,
                                   damping, back_emf, dt, task, mode)  # fmt: skip
        except np.linalg.LinAlgError:
            completed = False
            break
        q = q + dt * qd
        if not np.all(np.isfinite(q)):
            completed = False
            break
    margin, j, t, value = best
    return PostureCheck(robot.joint_names[j], t, margin, value, float(lo[j]), float(hi[j]),
                        k, completed)  # fmt: skip


def _voltage_step(
    model: pin.Model, data: pin.Data, J: FloatArray, K: FloatArray, SP: FloatArray,
    gains: LoopGains, q: FloatArray, qd: FloatArray, a0: FloatArray, posture: FloatArray,
    volt: FloatArray, rotor: FloatArray, damping: FloatArray, back_emf: FloatArray, dt: float,
    task: Task, mode: str,
) -> FloatArray:  # fmt: skip
    """The new velocity of a voltage law (linearly implicit Euler in qd: the damping, back-EMF
    and kd terms at the new velocity): with the estimator learned perfectly (``s = 0``, its
    output ``K phi`` solved with qdd), or without one (``feedback``)."""
    n, m = q.shape[0], J.shape[0]
    D = pin.crba(model, data, q)
    S = volt[:, None] * (np.triu(D) + np.triu(D, 1).T + np.diag(rotor))
    h0 = volt * pin.nonLinearEffects(model, data, q, qd)
    drag = np.diag(volt * damping + back_emf) + gains.d_null * SP + gains.kd * K @ J
    top = K @ a0 + posture - h0 + S @ qd / dt
    if mode == "feedback":
        return np.asarray(np.linalg.solve(S / dt + drag, top))
    A = np.block([[S / dt + drag, -K], [J / dt + gains.kd * J, np.zeros((m, m))]])
    rhs = np.concatenate([top, a0 - _bias(task, q, qd, J) + J @ qd / dt])
    return np.asarray(np.linalg.solve(A, rhs)[:n])
