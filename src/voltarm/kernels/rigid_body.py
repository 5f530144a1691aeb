"""Compiled (numba) rigid-body algorithms for chains and trees of revolute and prismatic joints.

The plant's derivative and the controller's kinematics run thousands of times per simulated
second; from Python, each small numpy or Pinocchio call costs microseconds of overhead. These
kernels take the same model as Pinocchio (:class:`~voltarm.kernels.tree.Tree`, read once from a
``pinocchio.Model`` by :mod:`voltarm.kernels.tree`) and compute, without leaving compiled code:

- :func:`aba`, :func:`aba_into`: the articulated-body algorithm (Featherstone), joint
  accelerations from torques;
- :func:`frame_kinematics`: the world pose of a frame and its world-aligned Jacobian.

The scratch memory is a :class:`Workspace` allocated once per run, so the inner loops neither
allocate nor unpack long argument lists; the spatial transforms are :mod:`voltarm.kernels.spatial`.
The electric arm's derivative, RK4 and sampling period built on them are
:mod:`voltarm.kernels.plant`.

They are checked against Pinocchio's ``aba``, ``getFrameJacobian`` and frame placements in the
tests. Spatial vectors here are ordered (angular, linear), as in Featherstone's book.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from voltarm.kernels.jit import no_alloc_inline, no_alloc_inner
from voltarm.kernels.spatial import (
    force_to_parent_add,
    inertia_to_parent_add,
    motion_to_child,
    placement_into,
)
from voltarm.kernels.tree import PRISMATIC, REVOLUTE, Tree

__all__ = [
    "PRISMATIC",
    "REVOLUTE",
    "Tree",
    "Workspace",
    "aba",
    "aba_into",
    "frame_kinematics",
    "new_workspace",
    "workspace",
]


#: The most blocks of n a plant state has: ``q, qd, I``, the winding and housing temperatures,
#: the bristle.
STATE_BLOCKS_MAX = 6


class Workspace(NamedTuple):
    """Scratch arrays of the ABA and RK4 kernels for n joints (see :func:`workspace`)."""

    R: np.ndarray  # (n, 3, 3) joint rotation in the parent
    p: np.ndarray  # (n, 3) joint origin in the parent
    v: np.ndarray  # (n + 1, 6) body velocities; row n: the base
    c: np.ndarray  # (n, 6) velocity-product accelerations
    IA: np.ndarray  # (n, 6, 6) articulated inertias
    pA: np.ndarray  # (n, 6) articulated bias forces  # noqa: N815 (Featherstone's name)
    U: np.ndarray  # (n, 6) IA S
    D: np.ndarray  # (n,) S^T IA S + armature
    u: np.ndarray  # (n,) tau - S^T pA
    a: np.ndarray  # (n + 1, 6) body accelerations; row n: the base (-gravity)
    Ia: np.ndarray  # (6, 6) articulated inertia passed to the parent
    f6: np.ndarray  # (6,) spatial scratch
    tau: np.ndarray  # (n,) joint torques
    u_in: np.ndarray  # (n,) circuit input v - phi
    stage: np.ndarray  # (STATE_BLOCKS_MAX n,) RK4 stage state (its first len(x) used)
    k: np.ndarray  # (4, STATE_BLOCKS_MAX n) RK4 slopes


def new_workspace(n: int) -> Workspace:
    """Allocate the scratch arrays for n joints (once per run; the kernels reuse them).

    From Python it allocates without compiling anything (0.4 s of a first run); compiled, as
    :func:`workspace`, it serves the kernels that allocate their own.
    """
    return Workspace(
        np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n + 1, 6)), np.zeros((n, 6)),
        np.zeros((n, 6, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.zeros(n), np.zeros(n),
        np.zeros((n + 1, 6)), np.zeros((6, 6)), np.zeros(6),
        np.zeros(n), np.zeros(n), np.zeros(STATE_BLOCKS_MAX * n),
        np.zeros((4, STATE_BLOCKS_MAX * n)),
    )  # fmt: skip


#: :func:`new_workspace` compiled: the same arrays, allocated inside the kernels.
workspace = njit(cache=True)(new_workspace)


@no_alloc_inline
def _velocities_into(x: np.ndarray, tree: Tree, ws: Workspace) -> None:  # pragma: no cover
    """The ABA's first pass, root to leaves: joint placements, body velocities, the
    velocity-product accelerations ``c`` and bias forces ``v x* (I v)``, and ``IA = I``."""
    n = tree.parent.shape[0]
    parent, jtype, axis = tree.parent, tree.jtype, tree.axis
    R, p, v, c, IA, pA = ws.R, ws.p, ws.v, ws.c, ws.IA, ws.pA
    acc, f6 = ws.a, ws.f6
    I6 = tree.inertia6
    for k in range(6):
        v[n, k] = 0.0
        acc[n, k] = 0.0 if k < 3 else -tree.gravity[k - 3]
    for i in range(n):  # velocities, bias accelerations and forces, root to leaves
        placement_into(i, x[i], tree, R, p)
        j = parent[i] if parent[i] >= 0 else n
        motion_to_child(R, p, i, v, j, v, i)
        w = x[n + i]
        off = 0 if jtype[i] == REVOLUTE else 3
        s0, s1, s2 = axis[i, 0] * w, axis[i, 1] * w, axis[i, 2] * w
        v[i, off] += s0
        v[i, off + 1] += s1
        v[i, off + 2] += s2
        # c = v x (S qd): S qd is angular (revolute) or linear (prismatic)
        w0, w1, w2, l0, l1, l2 = v[i, 0], v[i, 1], v[i, 2], v[i, 3], v[i, 4], v[i, 5]
        if off == 0:
            c[i, 0] = w1 * s2 - w2 * s1
            c[i, 1] = w2 * s0 - w0 * s2
            c[i, 2] = w0 * s1 - w1 * s0
            c[i, 3] = l1 * s2 - l2 * s1
            c[i, 4] = l2 * s0 - l0 * s2
            c[i, 5] = l0 * s1 - l1 * s0
        else:
            c[i, 0] = 0.0
            c[i, 1] = 0.0
            c[i, 2] = 0.0
            c[i, 3] = w1 * s2 - w2 * s1
            c[i, 4] = w2 * s0 - w0 * s2
            c[i, 5] = w0 * s1 - w1 * s0
        for r in range(6):  # f6 = I v ; IA = I
            s = 0.0
            for k in range(6):
                e = I6[i, r, k]
                IA[i, r, k] = e
                s += e * v[i, k]
            f6[r] = s
        n0, n1, n2, g0, g1, g2 = f6[0], f6[1], f6[2], f6[3], f6[4], f6[5]
        pA[i, 0] = w1 * n2 - w2 * n1 + l1 * g2 - l2 * g1  # v x* (I v)
        pA[i, 1] = w2 * n0 - w0 * n2 + l2 * g0 - l0 * g2
        pA[i, 2] = w0 * n1 - w1 * n0 + l0 * g1 - l1 * g0
        pA[i, 3] = w1 * g2 - w2 * g1
        pA[i, 4] = w2 * g0 - w0 * g2
        pA[i, 5] = w0 * g1 - w1 * g0


@no_alloc_inline
def _articulated_into(tau: np.ndarray, tree: Tree, ws: Workspace) -> None:  # pragma: no cover
    """The ABA's second pass, leaves to root: articulated inertias and bias forces."""
    n = tree.parent.shape[0]
    parent, jtype, axis = tree.parent, tree.jtype, tree.axis
    R, p, c, IA, pA, U = ws.R, ws.p, ws.c, ws.IA, ws.pA, ws.U
    D, u, Ia, f6 = ws.D, ws.u, ws.Ia, ws.f6
    for i in range(n - 1, -1, -1):  # articulated inertias, leaves to root
        off = 0 if jtype[i] == REVOLUTE else 3
        a0, a1, a2 = axis[i, 0], axis[i, 1], axis[i, 2]
        for r in range(6):
            U[i, r] = IA[i, r, off] * a0 + IA[i, r, off + 1] * a1 + IA[i, r, off + 2] * a2
        d = tree.armature[i] + U[i, off] * a0 + U[i, off + 1] * a1 + U[i, off + 2] * a2
        uu = tau[i] - (pA[i, off] * a0 + pA[i, off + 1] * a1 + pA[i, off + 2] * a2)
        D[i] = d
        u[i] = uu
        j = parent[i]
        if j >= 0:
            inv_d = 1.0 / d
            for r in range(6):
                ur = U[i, r] * inv_d
                for k in range(6):
                    Ia[r, k] = IA[i, r, k] - ur * U[i, k]
            for r in range(6):
                s = pA[i, r] + U[i, r] * (uu * inv_d)
                for k in range(6):
                    s += Ia[r, k] * c[i, k]
                f6[r] = s
            force_to_parent_add(R, p, i, f6, pA, j)
            inertia_to_parent_add(R, p, i, Ia, IA, j)


@no_alloc_inline
def _accelerations_into(tree: Tree, ws: Workspace, out: np.ndarray) -> None:  # pragma: no cover
    """The ABA's third pass, root to leaves: body and joint accelerations into ``out[n:2n]``."""
    n = tree.parent.shape[0]
    parent, jtype, axis = tree.parent, tree.jtype, tree.axis
    R, p, c, U, D, u, acc = ws.R, ws.p, ws.c, ws.U, ws.D, ws.u, ws.a
    for i in range(n):  # accelerations, root to leaves
        j = parent[i] if parent[i] >= 0 else n
        motion_to_child(R, p, i, acc, j, acc, i)
        s = u[i]
        for k in range(6):
            acc[i, k] += c[i, k]
            s -= U[i, k] * acc[i, k]
        qdd = s / D[i]
        out[n + i] = qdd
        off = 0 if jtype[i] == REVOLUTE else 3
        acc[i, off] += axis[i, 0] * qdd
        acc[i, off + 1] += axis[i, 1] * qdd
        acc[i, off + 2] += axis[i, 2] * qdd


@no_alloc_inner
def aba_into(
    x: np.ndarray, tau: np.ndarray, tree: Tree, ws: Workspace, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """Joint accelerations of ``(D(q) + diag(armature)) qdd + C qd + G = tau`` for the state
    ``x = [q, qd, ...]``, written into ``out[n:2n]`` (Featherstone's articulated-body
    algorithm in the joint frames). Row n of ``ws.v`` and ``ws.a`` is the fixed base."""
    _velocities_into(x, tree, ws)
    _articulated_into(tau, tree, ws)
    _accelerations_into(tree, ws, out)


@njit(cache=True, error_model="numpy")
def aba(
    q: np.ndarray, qd: np.ndarray, tau: np.ndarray, tree: Tree
) -> np.ndarray:  # pragma: no cover - compiled
    """Joint accelerations of ``(D(q) + diag(armature)) qdd + C qd + G = tau``."""
    n = q.shape[0]
    x = np.empty(2 * n)
    x[:n] = q
    x[n:] = qd
    out = np.empty(2 * n)
    aba_into(x, tau, tree, workspace(n), out)
    return out[n:].copy()


@njit(cache=True, error_model="numpy")
def frame_kinematics(
    q: np.ndarray, frame_joint: int, frame_rot: np.ndarray, frame_pos: np.ndarray, tree: Tree
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """World position (3), rotation (3 x 3) and world-aligned Jacobian (6 x n, linear rows
    first, as Pinocchio's LOCAL_WORLD_ALIGNED) of a frame attached to ``frame_joint`` (index
    into the kernel's joints, -1 for the world) with placement (frame_rot, frame_pos)."""
    n = q.shape[0]
    parent, jtype, axis = tree.parent, tree.jtype, tree.axis
    Rw = np.empty((n, 3, 3))
    pw = np.empty((n, 3))
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    for i in range(n):
        placement_into(i, q[i], tree, R, p)
        j = parent[i]
        for a in range(3):
            if j < 0:
                pw[i, a] = p[i, a]
                for b in range(3):
                    Rw[i, a, b] = R[i, a, b]
                continue
            pw[i, a] = (
                pw[j, a] + Rw[j, a, 0] * p[i, 0] + Rw[j, a, 1] * p[i, 1] + Rw[j, a, 2] * p[i, 2]
            )
            for b in range(3):
                Rw[i, a, b] = (
                    Rw[j, a, 0] * R[i, 0, b] + Rw[j, a, 1] * R[i, 1, b] + Rw[j, a, 2] * R[i, 2, b]
                )
    Rf = np.empty((3, 3))
    pf = np.empty(3)
    if frame_joint >= 0:
        f = frame_joint
        for a in range(3):
            pf[a] = pw[f, a]
            for b in range(3):
                pf[a] += Rw[f, a, b] * frame_pos[b]
                Rf[a, b] = (
                    Rw[f, a, 0] * frame_rot[0, b]
                    + Rw[f, a, 1] * frame_rot[1, b]
                    + Rw[f, a, 2] * frame_rot[2, b]
                )
    else:
        for a in range(3):  # loops: a slice copy compiles numba's shape-mismatch message
            pf[a] = frame_pos[a]
            for b in range(3):
                Rf[a, b] = frame_rot[a, b]
    J = np.zeros((6, n))
    k = frame_joint
    while k >= 0:
        ax0 = Rw[k, 0, 0] * axis[k, 0] + Rw[k, 0, 1] * axis[k, 1] + Rw[k, 0, 2] * axis[k, 2]
        ax1 = Rw[k, 1, 0] * axis[k, 0] + Rw[k, 1, 1] * axis[k, 1] + Rw[k, 1, 2] * axis[k, 2]
        ax2 = Rw[k, 2, 0] * axis[k, 0] + Rw[k, 2, 1] * axis[k, 1] + Rw[k, 2, 2] * axis[k, 2]
        if jtype[k] == REVOLUTE:
            d0, d1, d2 = pf[0] - pw[k, 0], pf[1] - pw[k, 1], pf[2] - pw[k, 2]
            J[0, k] = ax1 * d2 - ax2 * d1
            J[1, k] = ax2 * d0 - ax0 * d2
            J[2, k] = ax0 * d1 - ax1 * d0
            J[3, k], J[4, k], J[5, k] = ax0, ax1, ax2
        else:
            J[0, k], J[1, k], J[2, k] = ax0, ax1, ax2
        k = parent[k]
    return pf, Rf, J
