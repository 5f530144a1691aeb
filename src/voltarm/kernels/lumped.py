"""The lumped uncertainty of a task-space voltage law, from the plant's true state (numba).

``docs/gains.md`` (section 2) writes the plant as the law sees it,

    v = Sigma Jh^+ A + v_null + psi                                                   [V]

with ``A = J(q) qdd + Jdot(q, qd) qd`` the task acceleration, ``v_null`` the law's null-space
posture term (zero on a square task), and ``psi`` everything else: back-EMF, gravity,
Coriolis, friction, the armature's resistance and inductance, and the errors of ``Sigma`` and
``Jh``. The law's adaptation error is then ``s = psi - f`` (with the acceleration the law
measures, the backward difference of ``J qd`` over a tick, in place of the true one), and its
estimator ``f`` is meant to learn ``psi``.

:func:`true_accelerations` takes the joint accelerations at the ticks from the plant's own
derivative (the true inertia with the payload, the true motor parameters, friction; the
voltage ``v`` applied by the amplifier and the disturbance ``phi`` in the circuit), and
:func:`lumped_rows` the task acceleration from them and ``psi`` itself, at the true ``q, qd``.
The voltage side is the plant's circuit, ``v = R I + L dI/dt + Kb qd / r + phi``: the applied
voltage, exactly.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from voltarm.kernels.dynamics import point_acceleration
from voltarm.kernels.plant import electric_derivative
from voltarm.kernels.rigid_body import frame_kinematics
from voltarm.kernels.task import TaskLaw, damped_apply, inverse_apply
from voltarm.kernels.tree import Tree


class LumpedLaw(NamedTuple):
    """What :func:`lumped_rows` needs of a law: the terms of its voltage that it knows.

    Attributes:
        tree: The law's kinematic model (the kinematics are the plant's: an uncertain payload
            or mass changes the dynamics only).
        law: The task and the inverse of ``Jh = scale J``.
        vscale: The voltage scale ``Sigma`` [V s^2/rad], (n, n).
        k_null: Null-space posture gain (0: off). d_null: Its damping.
        q_null: The posture [rad], (n,): the law's own array (it takes q at its first tick).
    """

    tree: Tree
    law: TaskLaw
    vscale: np.ndarray
    k_null: float
    d_null: float
    q_null: np.ndarray


@njit(cache=True, error_model="numpy")
def true_accelerations(
    q: np.ndarray, qd: np.ndarray, current: np.ndarray, v: np.ndarray, phi: np.ndarray,
    tree: tuple, drive: tuple, ws: tuple, out: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The plant's joint accelerations ``qdd`` at each row of ``q, qd, I`` (N, n) with the
    applied voltage ``v`` and the disturbance ``phi`` (:func:`voltarm.kernels.plant.
    electric_derivative`, the plant's model as plain tuples), into ``out`` (N, n)."""
    N, n = q.shape
    x = np.empty(3 * n)
    u = np.empty(n)
    for j in range(N):
        for c in range(n):
            x[c] = q[j, c]
            x[n + c] = qd[j, c]
            x[2 * n + c] = current[j, c]
            u[c] = v[j, c] - phi[j, c]
        xdot = electric_derivative(x, u, tree, drive, ws)
        for c in range(n):
            out[j, c] = xdot[n + c]


@njit(cache=True, error_model="numpy")
def lumped_rows(
    q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, v: np.ndarray, law: LumpedLaw,
    out: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """``psi = v - Sigma Jh^+ (J qdd + Jdot qd) - v_null`` at each row (N, n) of the true
    ``q, qd``, the plant's ``qdd`` and the applied ``v``, into ``out`` (N, n) [V]."""
    N, n = q.shape
    task = law.law.task
    rows = task.rows
    m_lin = rows.shape[0]
    m = m_lin + (3 if task.pose else 0)
    posture_on = law.k_null > 0.0 or law.d_null > 0.0
    Jh = np.empty((m, n))
    A = np.empty((m, 1))
    posture = np.zeros(n)
    for j in range(N):
        _, _, J6 = frame_kinematics(q[j], task.frame_joint, task.frame_rot, task.frame_pos,
                                    law.tree)  # fmt: skip
        acc = point_acceleration(q[j], qd[j], qdd[j], task.frame_joint, task.frame_pos,
                                 law.tree)  # fmt: skip
        for i in range(m):
            r = rows[i] if i < m_lin else 3 + (i - m_lin)
            A[i, 0] = acc[r]
            for c in range(n):
                Jh[i, c] = law.law.scale * J6[r, c]
        sol = inverse_apply(Jh, A, law.law.exact, law.law.damping)
        if posture_on:  # as the law: Sigma (I - Jh^+ Jh) (k_null (q_null - q) - d_null qd)
            P = damped_apply(Jh, Jh, law.law.damping)
            for i in range(n):
                term = 0.0
                for c in range(n):
                    nk = (1.0 if i == c else 0.0) - P[i, c]
                    term += nk * law.k_null * (law.q_null[c] - q[j, c]) - nk * law.d_null * qd[j, c]
                posture[i] = term
        for i in range(n):
            known = 0.0
            for c in range(n):
                known += law.vscale[i, c] * (sol[c, 0] + posture[c])
            out[j, i] = v[j, i] - known
