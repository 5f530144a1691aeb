"""The compiled plant's derivative at rows of states, and the task frame's true motion there
(numba): what the compiled plant's :meth:`~voltarm.plants.CompiledArm.derivative` and the
record's lumped uncertainty ``psi`` (:mod:`voltarm.sim.lumped`) need of the plant.

:func:`plant_rows` evaluates the plant's derivative at each row
(:func:`voltarm.kernels.plant.electric_derivative_into`: for ``psi``, at the true state with the
voltage ``v`` the amplifier applied and the disturbance ``phi``: the true inertia with the
payload, the true motor parameters, friction). For ``psi`` its articulated-body algorithm leaves
the bodies' velocities and accelerations in the workspace, from which the task frame's
acceleration ``J qdd + Jdot qd`` is read; the frame's Jacobian at the true ``q`` comes from
:func:`voltarm.kernels.rigid_body.frame_kinematics`.

One kernel for both, compiled once per machine: each kernel compiled apart is a library whose
optimisation and machine code repeat those of the kernels it calls, and ``psi``'s own kernel,
calling the derivative's, took 2.4 s of a first run (1.2 s of it LLVM's) on top of the
derivative's 5 s. With the law's terms (the inverse of ``Jh``, the null-space posture) compiled
in too it took about 3.7 s; they are a few batched numpy operations (:mod:`voltarm.sim.lumped`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voltarm.kernels.dynamics import point_acceleration
from voltarm.kernels.plant import Drive, electric_derivative_into
from voltarm.kernels.rigid_body import Workspace, frame_kinematics
from voltarm.kernels.tree import Tree

#: The ``frame`` argument of :func:`plant_rows` when only the derivative is wanted (the layout
#: of a task frame's rotation as :mod:`voltarm.kernels.models` builds it, so that both calls
#: are one compilation).
NO_FRAME = (-1, np.asfortranarray(np.eye(3)), np.zeros(3))


@njit(cache=True, error_model="numpy")
def plant_rows(
    x: np.ndarray, u: np.ndarray, tree: tuple, drive: tuple, ws: tuple, out: np.ndarray,
    frame: tuple, acc: np.ndarray, jac: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The plant's derivative ``out[j]`` at each row ``x[j]`` (N, m) of states for the circuit
    input ``u[j] = v - phi`` (N, n); with ``acc`` of N rows, also the task frame's acceleration
    and Jacobian there.

    Args:
        tree, drive: The compiled plant's model as plain tuples (numba types named tuples from
            Python slowly). Its kinematics are the controller's too (an uncertain payload or
            mass changes the dynamics only).
        ws: The workspace, a tuple of :func:`~voltarm.kernels.rigid_body.new_workspace`
            (allocated in Python, so that the compiled allocator is not compiled for this).
        out: Out, (N, m): the state derivatives.
        frame: The task frame: ``(joint, rotation, position)`` of
            :class:`voltarm.kernels.task.TaskKernel` (:data:`NO_FRAME` with no frame wanted).
        acc: Out, (N, 6): the classical acceleration of the frame's origin [m/s^2], then the
            angular acceleration [rad/s^2], world frame; (0, 6): not wanted.
        jac: Out, (N, 6, n): the frame's world-aligned Jacobian, linear rows first.
    """
    frame_joint, frame_rot, frame_pos = frame
    kinematics = Tree(*tree)
    model = Drive(*drive)
    work = Workspace(*ws)
    N = x.shape[0]
    n = u.shape[1]
    motion = acc.shape[0] == N
    for j in range(N):
        electric_derivative_into(x[j], u[j], kinematics, model, work, out[j])
        if not motion:  # its ABA left ws.R, ws.v, ws.a for the frame's acceleration
            continue
        _frame_acceleration(frame_joint, frame_pos, kinematics.parent, kinematics.gravity,
                            work.R, work.v, work.a, acc[j])  # fmt: skip
        _, _, J6 = frame_kinematics(x[j, :n], frame_joint, frame_rot, frame_pos, kinematics)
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
