"""Compiled (numba) rigid-body algorithms for chains and trees of revolute and prismatic joints.

The plant's derivative and the controller's kinematics run thousands of times per simulated
second; from Python, each small numpy or Pinocchio call costs microseconds of overhead. These
kernels take the same model as Pinocchio (read once from a ``pinocchio.Model``: joint types,
axes, placements, inertias, armature) and compute, without leaving compiled code:

- :func:`aba`: the articulated-body algorithm (Featherstone), joint accelerations from torques;
- :func:`frame_kinematics`: the world pose of a frame and its world-aligned Jacobian;
- :func:`electric_rk4`: RK4 steps of the electrically driven arm (scara.md §1).

They are checked against Pinocchio's ``aba``, ``getFrameJacobian`` and frame placements in the
tests. Spatial vectors here are ordered (angular, linear), as in Featherstone's book.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numba import njit

REVOLUTE = 0
PRISMATIC = 1
#: Velocity scale of the smooth Coulomb friction ``F_c tanh(qd / eps)`` [rad/s or m/s].
FRICTION_EPS = 1e-3

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class KinematicTree:
    """A Pinocchio model in flat arrays for the kernels (index i = joint i + 1 of Pinocchio).

    Attributes:
        parent: Parent index (-1 for the root), (n,).
        jtype: ``REVOLUTE`` or ``PRISMATIC``, (n,).
        axis: Joint axis in the joint frame, (n, 3).
        rot: Rotation of the joint frame in its parent at q = 0, (n, 3, 3).
        pos: Position of the joint frame in its parent, (n, 3).
        mass: Body masses, (n,).
        com: Body centers of mass in the joint frame, (n, 3).
        inertia: Rotational inertia about the COM in the joint frame, (n, 3, 3).
        gravity: Gravity vector in the world [m/s^2], (3,).
    """

    parent: np.ndarray
    jtype: np.ndarray
    axis: np.ndarray
    rot: np.ndarray
    pos: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray

    @classmethod
    def from_pinocchio(cls, model: pin.Model) -> KinematicTree:
        """Read a model whose joints are all 1-DOF revolute or prismatic.

        Raises:
            ValueError: On any other joint type (the caller falls back to Pinocchio).
        """
        n = model.njoints - 1
        parent = np.empty(n, dtype=np.int64)
        jtype = np.empty(n, dtype=np.int64)
        axis = np.zeros((n, 3))
        rot = np.zeros((n, 3, 3))
        pos = np.zeros((n, 3))
        mass = np.zeros(n)
        com = np.zeros((n, 3))
        inertia = np.zeros((n, 3, 3))
        for i in range(n):
            jid = i + 1
            joint = model.joints[jid]
            if joint.idx_q != i or joint.idx_v != i:
                raise ValueError("joints must be 1-DOF and in model order")
            short = joint.shortname()
            kind = short.replace("JointModel", "")
            if kind in ("RX", "RY", "RZ"):
                jtype[i], axis[i] = REVOLUTE, _AXES[kind[1]]
            elif kind in ("PX", "PY", "PZ"):
                jtype[i], axis[i] = PRISMATIC, _AXES[kind[1]]
            elif kind == "RevoluteUnaligned":
                jtype[i], axis[i] = REVOLUTE, np.array(joint.extract().axis)
            elif kind == "PrismaticUnaligned":
                jtype[i], axis[i] = PRISMATIC, np.array(joint.extract().axis)
            else:
                raise ValueError(f"joint type {short} is not supported by the compiled kernels")
            parent[i] = model.parents[jid] - 1
            placement = model.jointPlacements[jid]
            rot[i] = placement.rotation
            pos[i] = placement.translation
            body = model.inertias[jid]
            mass[i] = body.mass
            com[i] = body.lever
            inertia[i] = body.inertia
        gravity = np.array(model.gravity.linear)
        return cls(parent, jtype, axis, rot, pos, mass, com, inertia, gravity)


@njit(cache=True, error_model="numpy")
def _mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Small matrix product with plain loops (numba's ``@`` calls BLAS, slow at this size)."""
    n, k = A.shape
    m = B.shape[1]
    C = np.zeros((n, m))
    for i in range(n):
        for r in range(k):
            a = A[i, r]
            if a != 0.0:
                for j in range(m):
                    C[i, j] += a * B[r, j]
    return C


@njit(cache=True, error_model="numpy")
def _mtm(A: np.ndarray, B: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``A^T B`` with plain loops."""
    k, n = A.shape
    m = B.shape[1]
    C = np.zeros((n, m))
    for r in range(k):
        for i in range(n):
            a = A[r, i]
            if a != 0.0:
                for j in range(m):
                    C[i, j] += a * B[r, j]
    return C


@njit(cache=True, error_model="numpy")
def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``A x`` with plain loops."""
    n, k = A.shape
    y = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for j in range(k):
            acc += A[i, j] * x[j]
        y[i] = acc
    return y


@njit(cache=True, error_model="numpy")
def _mtv(A: np.ndarray, x: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``A^T x`` with plain loops."""
    k, n = A.shape
    y = np.zeros(n)
    for r in range(k):
        xr = x[r]
        for i in range(n):
            y[i] += A[r, i] * xr
    return y


@njit(cache=True, error_model="numpy")
def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:  # pragma: no cover - compiled
    """Rodrigues: rotation by ``angle`` about the unit ``axis``."""
    x, y, z = axis[0], axis[1], axis[2]
    c, s = np.cos(angle), np.sin(angle)
    t = 1.0 - c
    R = np.empty((3, 3))
    R[0, 0] = c + x * x * t
    R[0, 1] = x * y * t - z * s
    R[0, 2] = x * z * t + y * s
    R[1, 0] = y * x * t + z * s
    R[1, 1] = c + y * y * t
    R[1, 2] = y * z * t - x * s
    R[2, 0] = z * x * t - y * s
    R[2, 1] = z * y * t + x * s
    R[2, 2] = c + z * z * t
    return R


@njit(cache=True, error_model="numpy")
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True, error_model="numpy")
def _skew(a: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2] = -a[2], a[1]
    S[1, 0], S[1, 2] = a[2], -a[0]
    S[2, 0], S[2, 1] = -a[1], a[0]
    return S


@njit(cache=True, error_model="numpy")
def _local_placement(
    i: int, q: float, jtype: np.ndarray, axis: np.ndarray, rot: np.ndarray, pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Placement (R, p) of joint frame i in its parent at joint position q."""
    if jtype[i] == REVOLUTE:
        return _mm(rot[i], _rotation(axis[i], q)), pos[i].copy()
    return rot[i].copy(), pos[i] + _mv(rot[i], axis[i] * q)


@njit(cache=True, error_model="numpy")
def _motion_transform(R: np.ndarray, p: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Plucker transform of motion vectors from the parent frame to the child frame whose
    placement in the parent is (R, p): ``[[E, 0], [-E [p]x, E]]`` with ``E = R^T``."""
    E = R.T
    X = np.zeros((6, 6))
    X[:3, :3] = E
    X[3:, 3:] = E
    X[3:, :3] = -_mm(E, _skew(p))
    return X


@njit(cache=True, error_model="numpy")
def _spatial_inertia(m: float, c: np.ndarray, Ic: np.ndarray) -> np.ndarray:  # pragma: no cover
    """6 x 6 spatial inertia at the body origin from mass, COM and inertia about the COM."""
    C = _skew(c)
    M = np.zeros((6, 6))
    M[:3, :3] = Ic - m * _mm(C, C)
    M[:3, 3:] = m * C
    M[3:, :3] = -m * C
    for k in range(3):
        M[3 + k, 3 + k] = m
    return M


@njit(cache=True, error_model="numpy")
def _crm(v: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Spatial cross product for motion vectors, ``v x``."""
    X = np.zeros((6, 6))
    W = _skew(v[:3])
    X[:3, :3] = W
    X[3:, 3:] = W
    X[3:, :3] = _skew(v[3:])
    return X


@njit(cache=True, error_model="numpy")
def _cross_m(v: np.ndarray, m: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``out = v x m`` for spatial motion vectors (angular, linear)."""
    w0, w1, w2, l0, l1, l2 = v[0], v[1], v[2], v[3], v[4], v[5]
    a0, a1, a2, b0, b1, b2 = m[0], m[1], m[2], m[3], m[4], m[5]
    out[0] = w1 * a2 - w2 * a1
    out[1] = w2 * a0 - w0 * a2
    out[2] = w0 * a1 - w1 * a0
    out[3] = l1 * a2 - l2 * a1 + w1 * b2 - w2 * b1
    out[4] = l2 * a0 - l0 * a2 + w2 * b0 - w0 * b2
    out[5] = l0 * a1 - l1 * a0 + w0 * b1 - w1 * b0


@njit(cache=True, error_model="numpy")
def _cross_f(v: np.ndarray, f: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``out = v x* f`` for a spatial force f (moment, force)."""
    w0, w1, w2, l0, l1, l2 = v[0], v[1], v[2], v[3], v[4], v[5]
    n0, n1, n2, f0, f1, f2 = f[0], f[1], f[2], f[3], f[4], f[5]
    out[0] = w1 * n2 - w2 * n1 + l1 * f2 - l2 * f1
    out[1] = w2 * n0 - w0 * n2 + l2 * f0 - l0 * f2
    out[2] = w0 * n1 - w1 * n0 + l0 * f1 - l1 * f0
    out[3] = w1 * f2 - w2 * f1
    out[4] = w2 * f0 - w0 * f2
    out[5] = w0 * f1 - w1 * f0


@njit(cache=True, error_model="numpy")
def _placement_into(
    i: int,
    q: float,
    jtype: np.ndarray,
    axis: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
    R: np.ndarray,
    p: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """(R, p) = placement of joint frame i in its parent at joint position q, in place."""
    if jtype[i] == REVOLUTE:
        x, y, z = axis[i, 0], axis[i, 1], axis[i, 2]
        c, s = np.cos(q), np.sin(q)
        t = 1.0 - c
        J00, J01, J02 = c + x * x * t, x * y * t - z * s, x * z * t + y * s
        J10, J11, J12 = y * x * t + z * s, c + y * y * t, y * z * t - x * s
        J20, J21, J22 = z * x * t - y * s, z * y * t + x * s, c + z * z * t
        for a in range(3):
            r0, r1, r2 = rot[i, a, 0], rot[i, a, 1], rot[i, a, 2]
            R[a, 0] = r0 * J00 + r1 * J10 + r2 * J20
            R[a, 1] = r0 * J01 + r1 * J11 + r2 * J21
            R[a, 2] = r0 * J02 + r1 * J12 + r2 * J22
            p[a] = pos[i, a]
    else:
        for a in range(3):
            R[a, 0], R[a, 1], R[a, 2] = rot[i, a, 0], rot[i, a, 1], rot[i, a, 2]
            p[a] = pos[i, a] + q * (
                rot[i, a, 0] * axis[i, 0] + rot[i, a, 1] * axis[i, 1] + rot[i, a, 2] * axis[i, 2]
            )


@njit(cache=True, error_model="numpy")
def _motion_transform_into(R: np.ndarray, p: np.ndarray, X: np.ndarray) -> None:  # pragma: no cover
    """X = Plucker transform parent -> child for a child at (R, p): [[E, 0], [-E [p]x, E]]."""
    for a in range(3):
        for b in range(3):
            e = R[b, a]  # E = R^T
            X[a, b] = e
            X[3 + a, 3 + b] = e
            X[a, 3 + b] = 0.0
    # -E [p]x, with [p]x = [[0, -p2, p1], [p2, 0, -p0], [-p1, p0, 0]]
    for a in range(3):
        e0, e1, e2 = R[0, a], R[1, a], R[2, a]
        X[3 + a, 0] = -(e1 * p[2] - e2 * p[1])
        X[3 + a, 1] = -(-e0 * p[2] + e2 * p[0])
        X[3 + a, 2] = -(e0 * p[1] - e1 * p[0])


def spatial_inertias(tree: KinematicTree) -> np.ndarray:
    """The constant 6 x 6 spatial inertia of every body at its joint frame, (n, 6, 6)."""
    n = tree.mass.shape[0]
    out = np.zeros((n, 6, 6))
    for i in range(n):
        m, c = tree.mass[i], tree.com[i]
        C = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
        out[i, :3, :3] = tree.inertia[i] - m * C @ C
        out[i, :3, 3:] = m * C
        out[i, 3:, :3] = -m * C
        out[i, 3:, 3:] = m * np.eye(3)
    return out


@njit(cache=True, error_model="numpy")
def aba(
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    armature: np.ndarray,
    parent: np.ndarray,
    jtype: np.ndarray,
    axis: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
    inertia6: np.ndarray,
    gravity: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """Joint accelerations of ``(D(q) + diag(armature)) qdd + C qd + G = tau`` (Featherstone's
    articulated-body algorithm; ``inertia6`` from :func:`spatial_inertias`)."""
    n = q.shape[0]
    qdd = np.empty(n)
    _aba_into(q, qd, tau, armature, parent, jtype, axis, rot, pos, inertia6, gravity,
              _workspace(n), qdd)  # fmt: skip
    return qdd


@njit(cache=True, error_model="numpy")
def _workspace(n: int) -> tuple:
    """Scratch arrays of :func:`_aba_into` for n joints (allocated once, reused)."""
    return (
        np.empty((n, 6, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6)),
        np.empty((n, 6, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.empty(n), np.empty(n),
        np.zeros((n, 6)), np.empty((3, 3)), np.empty(3), np.zeros(6), np.zeros(6),
        np.empty((6, 6)), np.empty((6, 6)), np.empty(6), np.empty(6), np.zeros(6),
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def _aba_into(
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    armature: np.ndarray,
    parent: np.ndarray,
    jtype: np.ndarray,
    axis: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
    inertia6: np.ndarray,
    gravity: np.ndarray,
    ws: tuple,
    qdd: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """:func:`aba` writing into ``qdd`` with the scratch arrays ``ws`` of :func:`_workspace`."""
    n = q.shape[0]
    X, S, v, c, IA, pA, U, D, u, a, R, p, vj, tmp, Ia, IaX, pa, ap, a0 = ws
    IA[:] = inertia6
    S[:] = 0.0
    for k in range(3):
        a0[3 + k] = -gravity[k]
    for i in range(n):
        _placement_into(i, q[i], jtype, axis, rot, pos, R, p)
        Xi = X[i]
        _motion_transform_into(R, p, Xi)
        off = 0 if jtype[i] == REVOLUTE else 3
        for k in range(3):
            S[i, off + k] = axis[i, k]
        for k in range(6):
            vj[k] = S[i, k] * qd[i]
        j = parent[i]
        for r in range(6):
            acc = vj[r]
            if j >= 0:
                for k in range(6):
                    acc += Xi[r, k] * v[j, k]
            v[i, r] = acc
        _cross_m(v[i], vj, c[i])
        for r in range(6):  # tmp = I v
            acc = 0.0
            for k in range(6):
                acc += IA[i, r, k] * v[i, k]
            tmp[r] = acc
        _cross_f(v[i], tmp, pA[i])
    for i in range(n - 1, -1, -1):
        for r in range(6):
            acc = 0.0
            for k in range(6):
                acc += IA[i, r, k] * S[i, k]
            U[i, r] = acc
        d = armature[i]
        uu = tau[i]
        for k in range(6):
            d += S[i, k] * U[i, k]
            uu -= S[i, k] * pA[i, k]
        D[i] = d
        u[i] = uu
        j = parent[i]
        if j >= 0:
            Xi = X[i]
            for r in range(6):
                for k in range(6):
                    Ia[r, k] = IA[i, r, k] - U[i, r] * U[i, k] / d
            for r in range(6):
                acc = pA[i, r] + U[i, r] * (uu / d)
                for k in range(6):
                    acc += Ia[r, k] * c[i, k]
                pa[r] = acc
            for r in range(6):  # IaX = Ia X
                for k in range(6):
                    acc = 0.0
                    for m in range(6):
                        acc += Ia[r, m] * Xi[m, k]
                    IaX[r, k] = acc
            for r in range(6):  # IA[j] += X^T IaX ; pA[j] += X^T pa
                accp = 0.0
                for m in range(6):
                    accp += Xi[m, r] * pa[m]
                pA[j, r] += accp
                for k in range(6):
                    acc = 0.0
                    for m in range(6):
                        acc += Xi[m, r] * IaX[m, k]
                    IA[j, r, k] += acc
    for i in range(n):
        j = parent[i]
        Xi = X[i]
        for r in range(6):
            acc = c[i, r]
            for k in range(6):
                acc += Xi[r, k] * (a[j, k] if j >= 0 else a0[k])
            ap[r] = acc
        acc = u[i]
        for k in range(6):
            acc -= U[i, k] * ap[k]
        qdd[i] = acc / D[i]
        for k in range(6):
            a[i, k] = ap[k] + S[i, k] * qdd[i]


@njit(cache=True, error_model="numpy")
def frame_kinematics(
    q: np.ndarray,
    frame_joint: int,
    frame_rot: np.ndarray,
    frame_pos: np.ndarray,
    parent: np.ndarray,
    jtype: np.ndarray,
    axis: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """World position (3), rotation (3 x 3) and world-aligned Jacobian (6 x n, linear rows
    first, as Pinocchio's LOCAL_WORLD_ALIGNED) of a frame attached to ``frame_joint`` (index
    into the kernel's joints, -1 for the world) with placement (frame_rot, frame_pos)."""
    n = q.shape[0]
    Rw = np.empty((n, 3, 3))
    pw = np.empty((n, 3))
    for i in range(n):
        R, p = _local_placement(i, q[i], jtype, axis, rot, pos)
        j = parent[i]
        if j >= 0:
            Rw[i] = _mm(Rw[j], R)
            pw[i] = pw[j] + _mv(Rw[j], p)
        else:
            Rw[i] = R
            pw[i] = p
    if frame_joint >= 0:
        Rf = _mm(Rw[frame_joint], frame_rot)
        pf = pw[frame_joint] + _mv(Rw[frame_joint], frame_pos)
    else:
        Rf = frame_rot.copy()
        pf = frame_pos.copy()
    J = np.zeros((6, n))
    k = frame_joint
    while k >= 0:
        a = _mv(Rw[k], axis[k])
        if jtype[k] == REVOLUTE:
            J[:3, k] = _cross(a, pf - pw[k])
            J[3:, k] = a
        else:
            J[:3, k] = a
        k = parent[k]
    return pf, Rf, J


@njit(cache=True, error_model="numpy")
def _electric_derivative_into(
    x: np.ndarray,
    u: np.ndarray,
    km_r: np.ndarray,
    b_r2: np.ndarray,
    kb_r: np.ndarray,
    res: np.ndarray,
    inv_l: np.ndarray,
    fv: np.ndarray,
    fc: np.ndarray,
    armature: np.ndarray,
    parent: np.ndarray,
    jtype: np.ndarray,
    axis: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
    inertia6: np.ndarray,
    gravity: np.ndarray,
    ws: tuple,
    tau: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    n = km_r.shape[0]
    for k in range(n):
        w = x[n + k]
        friction = fv[k] * w + fc[k] * np.tanh(w / FRICTION_EPS)
        tau[k] = km_r[k] * x[2 * n + k] - b_r2[k] * w - friction
        out[k] = x[n + k]
        out[2 * n + k] = (u[k] - res[k] * x[2 * n + k] - kb_r[k] * x[n + k]) * inv_l[k]
    _aba_into(x[:n], x[n : 2 * n], tau, armature, parent, jtype, axis, rot, pos, inertia6,
              gravity, ws, out[n : 2 * n])  # fmt: skip


@njit(cache=True, error_model="numpy")
def electric_derivative(
    x: np.ndarray,
    u: np.ndarray,
    km_r: np.ndarray,
    b_r2: np.ndarray,
    kb_r: np.ndarray,
    res: np.ndarray,
    inv_l: np.ndarray,
    fv: np.ndarray,
    fc: np.ndarray,
    armature: np.ndarray,
    parent: np.ndarray,
    jtype: np.ndarray,
    axis: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
    inertia6: np.ndarray,
    gravity: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """``xdot`` of the electric arm for the circuit input ``u = v - phi`` (scara.md §1)."""
    n = km_r.shape[0]
    out = np.empty(3 * n)
    ws = _workspace(n)
    args = (km_r, b_r2, kb_r, res, inv_l, fv, fc, armature, parent, jtype, axis, rot, pos,
            inertia6, gravity)  # fmt: skip
    _electric_derivative_into(x, u, *args, ws, np.empty(n), out)
    return out


@njit(cache=True, error_model="numpy")
def electric_advance(
    x: np.ndarray,
    v: np.ndarray,
    phi: np.ndarray,
    v_max: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    h: float,
    substeps: int,
    km_r: np.ndarray,
    b_r2: np.ndarray,
    kb_r: np.ndarray,
    res: np.ndarray,
    inv_l: np.ndarray,
    fv: np.ndarray,
    fc: np.ndarray,
    armature: np.ndarray,
    parent: np.ndarray,
    jtype: np.ndarray,
    axis: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
    inertia6: np.ndarray,
    gravity: np.ndarray,
) -> tuple[np.ndarray, int]:  # pragma: no cover - compiled
    """One sampling period of the loop: the amplifier clips ``v`` to ``±v_max``, the circuit
    sees ``v - phi``, RK4 advances the state; then the state is checked.

    Returns:
        The new state and a status: 0 fine, 1 non-finite, 2 a joint outside
        ``[lower, upper]`` (by more than 1e-9).
    """
    n = km_r.shape[0]
    u = np.empty(n)
    for k in range(n):
        vk = min(max(v[k], -v_max[k]), v_max[k])
        u[k] = vk - phi[k]
    y = electric_rk4(x, u, h, substeps, km_r, b_r2, kb_r, res, inv_l, fv, fc, armature, parent,
                     jtype, axis, rot, pos, inertia6, gravity)  # fmt: skip
    for k in range(3 * n):
        if not np.isfinite(y[k]):
            return y, 1
    for k in range(n):
        if y[k] < lower[k] - 1e-9 or y[k] > upper[k] + 1e-9:
            return y, 2
    return y, 0


@njit(cache=True, error_model="numpy")
def electric_rk4(
    x: np.ndarray,
    u: np.ndarray,
    h: float,
    substeps: int,
    km_r: np.ndarray,
    b_r2: np.ndarray,
    kb_r: np.ndarray,
    res: np.ndarray,
    inv_l: np.ndarray,
    fv: np.ndarray,
    fc: np.ndarray,
    armature: np.ndarray,
    parent: np.ndarray,
    jtype: np.ndarray,
    axis: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
    inertia6: np.ndarray,
    gravity: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """``substeps`` classic RK4 steps of length h with the circuit input u held."""
    n = km_r.shape[0]
    m = 3 * n
    ws = _workspace(n)
    tau = np.empty(n)
    y = x.copy()
    ytmp = np.empty(m)
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    args = (km_r, b_r2, kb_r, res, inv_l, fv, fc, armature, parent, jtype, axis, rot, pos,
            inertia6, gravity)  # fmt: skip
    for _ in range(substeps):
        _electric_derivative_into(y, u, *args, ws, tau, k1)
        for k in range(m):
            ytmp[k] = y[k] + 0.5 * h * k1[k]
        _electric_derivative_into(ytmp, u, *args, ws, tau, k2)
        for k in range(m):
            ytmp[k] = y[k] + 0.5 * h * k2[k]
        _electric_derivative_into(ytmp, u, *args, ws, tau, k3)
        for k in range(m):
            ytmp[k] = y[k] + h * k3[k]
        _electric_derivative_into(ytmp, u, *args, ws, tau, k4)
        for k in range(m):
            y[k] += (h / 6.0) * (k1[k] + 2.0 * (k2[k] + k3[k]) + k4[k])
    return y
