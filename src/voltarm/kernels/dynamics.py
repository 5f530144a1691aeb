"""Inverse dynamics for the compiled laws (numba): the recursive Newton-Euler algorithm
``tau = (D(q) + diag(armature)) qdd + C(q, qd) qd + G(q)`` and the task point's bias
acceleration ``Jdot(q, qd) qd`` (the classical acceleration at qdd = 0, world frame), on the
kernels' rigid-body model (:class:`voltarm.kernels.tree.Tree`, spatial vectors
``[angular, linear]`` in the joint frames, as the articulated-body algorithm there)."""

from __future__ import annotations

import numpy as np
from numba import njit

from voltarm.kernels.spatial import force_to_parent_add, motion_to_child, placement_into
from voltarm.kernels.tree import REVOLUTE, Tree


@njit(cache=True, error_model="numpy")
def _forward(
    q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, gravity: bool, tree: Tree
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Joint placements ``(R, p)`` in the parents, body velocities v and accelerations a
    (rows 0..n-1; row n: the base, accelerating at ``-gravity`` when ``gravity``)."""
    n = q.shape[0]
    parent, jtype, axis = tree.parent, tree.jtype, tree.axis
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    v = np.zeros((n + 1, 6))
    a = np.zeros((n + 1, 6))
    if gravity:
        for k in range(3):
            a[n, 3 + k] = -tree.gravity[k]
    for i in range(n):
        placement_into(i, q[i], tree, R, p)
        j = parent[i] if parent[i] >= 0 else n
        motion_to_child(R, p, i, v, j, v, i)
        motion_to_child(R, p, i, a, j, a, i)
        off = 0 if jtype[i] == REVOLUTE else 3
        s0, s1, s2 = axis[i, 0] * qd[i], axis[i, 1] * qd[i], axis[i, 2] * qd[i]
        w0, w1, w2, l0, l1, l2 = v[i, 0], v[i, 1], v[i, 2], v[i, 3], v[i, 4], v[i, 5]
        if off == 0:  # a += v x (S qd) + S qdd, with v before adding S qd
            a[i, 0] += w1 * s2 - w2 * s1
            a[i, 1] += w2 * s0 - w0 * s2
            a[i, 2] += w0 * s1 - w1 * s0
            a[i, 3] += l1 * s2 - l2 * s1
            a[i, 4] += l2 * s0 - l0 * s2
            a[i, 5] += l0 * s1 - l1 * s0
        else:
            a[i, 3] += w1 * s2 - w2 * s1
            a[i, 4] += w2 * s0 - w0 * s2
            a[i, 5] += w0 * s1 - w1 * s0
        for k in range(3):
            v[i, off + k] += axis[i, k] * qd[i]
            a[i, off + k] += axis[i, k] * qdd[i]
    return R, p, v, a


@njit(cache=True, error_model="numpy")
def rnea(
    q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, tree: Tree
) -> np.ndarray:  # pragma: no cover - compiled
    """``(D(q) + diag(armature)) qdd + C(q, qd) qd + G(q)`` [N m or N], (n,)."""
    n = q.shape[0]
    R, p, v, a = _forward(q, qd, qdd, True, tree)
    f = np.zeros((n + 1, 6))
    I6 = tree.inertia6
    for i in range(n):
        Ia = np.zeros(6)
        Iv = np.zeros(6)
        for r in range(6):
            for k in range(6):
                Ia[r] += I6[i, r, k] * a[i, k]
                Iv[r] += I6[i, r, k] * v[i, k]
        w0, w1, w2, l0, l1, l2 = v[i, 0], v[i, 1], v[i, 2], v[i, 3], v[i, 4], v[i, 5]
        n0, n1, n2, g0, g1, g2 = Iv[0], Iv[1], Iv[2], Iv[3], Iv[4], Iv[5]
        f[i, 0] += Ia[0] + w1 * n2 - w2 * n1 + l1 * g2 - l2 * g1  # I a + v x* (I v)
        f[i, 1] += Ia[1] + w2 * n0 - w0 * n2 + l2 * g0 - l0 * g2
        f[i, 2] += Ia[2] + w0 * n1 - w1 * n0 + l0 * g1 - l1 * g0
        f[i, 3] += Ia[3] + w1 * g2 - w2 * g1
        f[i, 4] += Ia[4] + w2 * g0 - w0 * g2
        f[i, 5] += Ia[5] + w0 * g1 - w1 * g0
    tau = np.empty(n)
    for i in range(n - 1, -1, -1):
        off = 0 if tree.jtype[i] == REVOLUTE else 3
        tau[i] = tree.armature[i] * qdd[i]
        for k in range(3):
            tau[i] += tree.axis[i, k] * f[i, off + k]
        j = tree.parent[i]
        if j >= 0:
            force_to_parent_add(R, p, i, f[i], f, j)
    return tau


@njit(cache=True, error_model="numpy", inline="always")
def point_acceleration(
    f: int, frame_pos: np.ndarray, v: np.ndarray, a: np.ndarray
) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """The classical linear acceleration of the point ``frame_pos`` on body ``f``, in body
    ``f``'s frame, from the body's spatial velocity ``v[f]`` and acceleration ``a[f]``
    (``[angular, linear]``): the spatial acceleration's linear part at the point plus
    ``w x v`` of the point."""
    x0, x1, x2 = frame_pos[0], frame_pos[1], frame_pos[2]
    w0, w1, w2 = v[f, 0], v[f, 1], v[f, 2]
    b0, b1, b2 = a[f, 0], a[f, 1], a[f, 2]
    vl0 = v[f, 3] + w1 * x2 - w2 * x1  # velocity of the point
    vl1 = v[f, 4] + w2 * x0 - w0 * x2
    vl2 = v[f, 5] + w0 * x1 - w1 * x0
    al0 = a[f, 3] + b1 * x2 - b2 * x1 + w1 * vl2 - w2 * vl1  # spatial + w x v: classical
    al1 = a[f, 4] + b2 * x0 - b0 * x2 + w2 * vl0 - w0 * vl2
    al2 = a[f, 5] + b0 * x1 - b1 * x0 + w0 * vl1 - w1 * vl0
    return al0, al1, al2


@njit(cache=True, error_model="numpy")
def bias_acceleration(
    q: np.ndarray, qd: np.ndarray, frame_joint: int, frame_pos: np.ndarray, tree: Tree
) -> np.ndarray:  # pragma: no cover - compiled
    """``Jdot(q, qd) qd`` of a frame at ``frame_pos`` on ``frame_joint`` [m/s^2], (3,), world
    frame: the classical acceleration of the point at qdd = 0, without gravity."""
    out = np.zeros(3)
    if frame_joint < 0:
        return out
    n = q.shape[0]
    R, _, v, a = _forward(q, qd, np.zeros(n), False, tree)
    f = frame_joint
    al0, al1, al2 = point_acceleration(f, frame_pos, v, a)
    chain = np.zeros(n, np.int64)  # the joints from the root to f
    depth = 0
    k = f
    while k >= 0:
        chain[depth] = k
        depth += 1
        k = tree.parent[k]
    Rw = np.eye(3)
    for d in range(depth - 1, -1, -1):
        i = chain[d]
        Rn = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                Rn[r, c] = Rw[r, 0] * R[i, 0, c] + Rw[r, 1] * R[i, 1, c] + Rw[r, 2] * R[i, 2, c]
        Rw = Rn
    for r in range(3):
        out[r] = Rw[r, 0] * al0 + Rw[r, 1] * al1 + Rw[r, 2] * al2
    return out
