"""The task frame's true motion at the ticks of a run, from the compiled plant (numba): what the
record's lumped uncertainty ``psi`` needs of the plant (:mod:`voltarm.sim.lumped`).

:func:`task_motion` evaluates the plant's derivative once per tick
(:func:`voltarm.kernels.plant.electric_derivative`, at the true state with the voltage ``v`` the
amplifier applied and the disturbance ``phi``: the true inertia with the payload, the true
motor parameters, friction). Its articulated-body algorithm leaves the bodies' velocities and
accelerations in its workspace, from which the task frame's acceleration ``J qdd + Jdot qd`` is
read; the frame's Jacobian at the true ``q`` comes from :func:`voltarm.kernels.rigid_body.
frame_kinematics`.

One small kernel, compiled once per machine: each kernel compiled apart repeats the machine
code of those it calls. With the law's terms (the inverse of ``Jh``, the null-space posture)
compiled in too it took about 3.7 s of a first run; they are a few batched numpy operations
(:mod:`voltarm.sim.lumped`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voltarm.kernels.dynamics import point_acceleration
from voltarm.kernels.plant import electric_derivative
from voltarm.kernels.rigid_body import frame_kinematics
from voltarm.kernels.tree import Tree


@njit(cache=True, error_model="numpy")
def task_motion(
    q: np.ndarray, qd: np.ndarray, current: np.ndarray, v: np.ndarray, phi: np.ndarray,
    tree: tuple, drive: tuple, frame: tuple, acc: np.ndarray, jac: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task frame's acceleration and Jacobian at each row (N, n) of the true ``q, qd, I``
    with the applied ``v`` and ``phi``.

    Args:
        tree, drive: The compiled plant's model as plain tuples (numba types named tuples from
            Python slowly). Its kinematics are the controller's too (an uncertain payload or
            mass changes the dynamics only).
        frame: The task frame: ``(joint, rotation, position)`` of
            :class:`voltarm.kernels.task.TaskKernel`.
        acc: Out, (N, 6): the classical acceleration of the frame's origin [m/s^2], then the
            angular acceleration [rad/s^2], world frame.
        jac: Out, (N, 6, n): the frame's world-aligned Jacobian, linear rows first.
    """
    frame_joint, frame_rot, frame_pos = frame
    kinematics = Tree(*tree)
    N, n = q.shape
    x = np.empty(3 * n)
    u = np.empty(n)
    ws = (np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n + 1, 6)), np.zeros((n, 6)),
          np.zeros((n, 6, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.zeros(n), np.zeros(n),
          np.zeros((n + 1, 6)), np.zeros((6, 6)), np.zeros(6), np.zeros(n), np.zeros(n),
          np.zeros(3 * n), np.zeros((4, 3 * n)))  # fmt: skip  # rigid_body.new_workspace
    for j in range(N):
        for c in range(n):
            x[c] = q[j, c]
            x[n + c] = qd[j, c]
            x[2 * n + c] = current[j, c]
            u[c] = v[j, c] - phi[j, c]
        electric_derivative(x, u, tree, drive, ws)  # its ABA leaves ws.R, ws.v, ws.a
        _frame_acceleration(frame_joint, frame_pos, kinematics.parent, kinematics.gravity,
                            ws[0], ws[2], ws[9], acc[j])  # fmt: skip
        _, _, J6 = frame_kinematics(q[j], frame_joint, frame_rot, frame_pos, kinematics)
        for r in range(6):
            for c in range(n):
                jac[j, r, c] = J6[r, c]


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
    b0, b1, b2 = a[f, 0], a[f, 1], a[f, 2]
    al0, al1, al2 = point_acceleration(f, frame_pos, vel, a)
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
