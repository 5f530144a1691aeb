"""The lumped uncertainty of a task-space voltage law, from the plant's true state (numba).

``docs/gains.md`` (section 2) writes the plant as the law sees it,

    v = Sigma Jh^+ A + v_null + psi                                                   [V]

with ``A = J(q) qdd + Jdot(q, qd) qd`` the task acceleration, ``v_null`` the law's null-space
posture term (zero on a square task), and ``psi`` everything else: back-EMF, gravity,
Coriolis, friction, the armature's resistance and inductance, and the errors of ``Sigma`` and
``Jh``. The law's adaptation error is then ``s = psi - f`` (with the acceleration the law
measures, the backward difference of ``J qd`` over a tick, in place of the true one), and its
estimator ``f`` is meant to learn ``psi``.

:func:`lumped_rows` takes the task acceleration at each tick from the plant itself: one
evaluation of its derivative (:func:`voltarm.kernels.plant.electric_derivative`, at the true
state with the voltage ``v`` the amplifier applied and the disturbance ``phi``: the true
inertia with the payload, the true motor parameters, friction), whose articulated-body
algorithm leaves the bodies' velocities and accelerations in its workspace, from which the task
frame's are read. For a plant without compiled kernels the caller gives the task accelerations.
The voltage side is the plant's circuit, ``v = R I + L dI/dt + Kb qd / r + phi``: the applied
voltage, exactly.

One kernel, compiled once per machine (about 3.6 s of CPU, measured on a loaded machine): each
kernel compiled apart repeats the machine code of those it calls, and the first version's
three kernels (the plant's accelerations, a forward pass for the frame's, the law's terms) took
5.6 s.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from voltarm.kernels.plant import electric_derivative
from voltarm.kernels.rigid_body import frame_kinematics
from voltarm.kernels.task import TaskKernel, damped_apply, inverse_apply
from voltarm.kernels.tree import Tree


class LumpedLaw(NamedTuple):
    """What :func:`lumped_rows` needs of a law: the terms of its voltage that it knows.

    Attributes:
        tree: The law's kinematic model (the kinematics are the plant's: an uncertain payload
            or mass changes the dynamics only).
        task: The law's task.
        scale: ``jacobian_scale``: the law inverts ``Jh = scale J``.
        exact: Exact inverse of a square Jh (else damped least squares). damping: Its lambda.
        vscale: The voltage scale ``Sigma`` [V s^2/rad], (n, n).
        k_null: Null-space posture gain (0: off). d_null: Its damping.
        q_null: The posture [rad], (n,): the law's own array (it takes q at its first tick).
    """

    tree: Tree
    task: TaskKernel
    scale: float
    exact: bool
    damping: float
    vscale: np.ndarray
    k_null: float
    d_null: float
    q_null: np.ndarray


@njit(cache=True, error_model="numpy")
def lumped_rows(
    q: np.ndarray, qd: np.ndarray, current: np.ndarray, v: np.ndarray, phi: np.ndarray,
    tree: tuple, drive: tuple, from_plant: bool, acc: np.ndarray, law: tuple, out: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """``psi = v - Sigma Jh^+ A - v_null`` [V] at each row (N, n) of the true ``q, qd, I``
    and the applied ``v``, into ``out`` (N, n).

    Args:
        tree, drive: The compiled plant's model as plain tuples (numba types named tuples
            from Python slowly; each array costs the wrapper that converts it). Its kinematics
            are the law's too.
        from_plant: Take the task accelerations from the plant's derivative and write them into
            ``acc``; else ``acc`` holds them (``drive`` is then not read).
        acc: The task frame's acceleration per row, (N, 6) [m/s^2, rad/s^2]: the classical
            acceleration of its origin, then the angular one, world frame.
        law: :func:`law_tuple` of a :class:`LumpedLaw`.
    """
    rows, pose, frame_joint, frame_rot, frame_pos = law[:5]
    scale, exact, damping, vscale, k_null, d_null, q_null = law[5:]
    kinematics = Tree(*tree)
    N, n = q.shape
    m_lin = rows.shape[0]
    m = m_lin + (3 if pose else 0)
    Jh = np.empty((m, n))
    A = np.empty((m, 1))
    posture = np.zeros(n)
    x = np.empty(3 * n)
    u = np.empty(n)
    ws = (np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n + 1, 6)), np.zeros((n, 6)),
          np.zeros((n, 6, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.zeros(n), np.zeros(n),
          np.zeros((n + 1, 6)), np.zeros((6, 6)), np.zeros(6), np.zeros(n), np.zeros(n),
          np.zeros(3 * n), np.zeros((4, 3 * n)))  # fmt: skip  # rigid_body.new_workspace
    for j in range(N):
        if from_plant:
            for c in range(n):
                x[c] = q[j, c]
                x[n + c] = qd[j, c]
                x[2 * n + c] = current[j, c]
                u[c] = v[j, c] - phi[j, c]
            electric_derivative(x, u, tree, drive, ws)  # its ABA leaves ws.R, ws.v, ws.a
            _frame_acceleration(frame_joint, frame_pos, kinematics.parent, kinematics.gravity,
                                ws[0], ws[2], ws[9], acc[j])  # fmt: skip
        _, _, J6 = frame_kinematics(q[j], frame_joint, frame_rot, frame_pos, kinematics)
        for i in range(m):
            r = rows[i] if i < m_lin else 3 + (i - m_lin)
            A[i, 0] = acc[j, r]
            for c in range(n):
                Jh[i, c] = scale * J6[r, c]
        sol = inverse_apply(Jh, A, exact, damping)
        if k_null > 0.0 or d_null > 0.0:  # as the law: Sigma (I - Jh^+ Jh) (k_null (q_null -
            P = damped_apply(Jh, Jh, damping)  # q) - d_null qd)
            for i in range(n):
                term = 0.0
                for c in range(n):
                    nk = (1.0 if i == c else 0.0) - P[i, c]
                    term += nk * k_null * (q_null[c] - q[j, c]) - nk * d_null * qd[j, c]
                posture[i] = term
        for i in range(n):
            known = 0.0
            for c in range(n):
                known += vscale[i, c] * (sol[c, 0] + posture[c])
            out[j, i] = v[j, i] - known


def law_tuple(law: LumpedLaw) -> tuple:
    """What :func:`lumped_rows` takes of a law: its task's rows, pose flag and frame, then its
    scale, inverse, voltage scale and null-space posture, as one plain tuple."""
    task = law.task
    return (task.rows, task.pose, task.frame_joint, task.frame_rot, task.frame_pos,
            law.scale, law.exact, law.damping, law.vscale, law.k_null, law.d_null,
            law.q_null)  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def _frame_acceleration(
    f: int, frame_pos: np.ndarray, parent: np.ndarray, gravity: np.ndarray, R: np.ndarray,
    vel: np.ndarray, a: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The acceleration of the point ``frame_pos`` on body ``f`` into ``out`` (6,), world
    frame: classical linear [m/s^2], then angular [rad/s^2], from the joints' placements ``R``
    in their parents and the bodies' velocities ``vel`` and accelerations ``a`` (in their own
    frames, ``[angular, linear]``) that the articulated-body algorithm left, its base
    accelerating at ``-gravity``."""
    if f < 0:  # a frame of the world
        for r in range(6):
            out[r] = 0.0
        return
    x0, x1, x2 = frame_pos[0], frame_pos[1], frame_pos[2]
    w0, w1, w2 = vel[f, 0], vel[f, 1], vel[f, 2]
    b0, b1, b2 = a[f, 0], a[f, 1], a[f, 2]
    vl0 = vel[f, 3] + w1 * x2 - w2 * x1  # velocity of the point
    vl1 = vel[f, 4] + w2 * x0 - w0 * x2
    vl2 = vel[f, 5] + w0 * x1 - w1 * x0
    al0 = a[f, 3] + b1 * x2 - b2 * x1 + w1 * vl2 - w2 * vl1  # spatial + w x v: classical
    al1 = a[f, 4] + b2 * x0 - b0 * x2 + w2 * vl0 - w0 * vl2
    al2 = a[f, 5] + b0 * x1 - b1 * x0 + w0 * vl1 - w1 * vl0
    Rw = np.eye(3)  # body f's orientation: the placements from f down to the root
    k = f
    while k >= 0:
        Rn = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                Rn[r, c] = R[k, r, 0] * Rw[0, c] + R[k, r, 1] * Rw[1, c] + R[k, r, 2] * Rw[2, c]
        Rw = Rn
        k = parent[k]
    for r in range(3):  # the base's -gravity taken back out of the linear part
        out[r] = Rw[r, 0] * al0 + Rw[r, 1] * al1 + Rw[r, 2] * al2 + gravity[r]
        out[3 + r] = Rw[r, 0] * b0 + Rw[r, 1] * b1 + Rw[r, 2] * b2
