"""What every compiled task-space law shares (numba): the task and its measurement, and the
linear algebra of the laws.

- :func:`measure_task`: tool kinematics, the task Jacobian, the measured task velocity and
  acceleration, and the task errors of :mod:`voltarm.robot.task` (position tasks on any subset
  of x, y, z; pose tasks with the orientation error ``log3(R_d R^T)``, computed as Pinocchio's
  :func:`log3`); :func:`task_signals` over a whole record.
- :class:`TaskLaw`: the task and how a law inverts its Jacobian ``Jh = scale J``:
  :func:`inverse_apply` (the exact inverse by :func:`solve`, or the damped least squares
  :func:`damped_apply`, ``Jh^+ = Jh^T (Jh Jh^T + lambda^2 I)^-1``, or ``(Jh^T Jh + lambda^2
  I)^-1 Jh^T`` for a tall Jh), and :func:`smallest_singular_value` for the singularity monitor.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from voltarm.kernels.jit import inner
from voltarm.kernels.rigid_body import frame_kinematics
from voltarm.kernels.tree import Tree

_EPS = float(np.finfo(float).eps)
#: Pinocchio's ``TaylorSeriesExpansion<double>::precision<2>()``, ``eps^(1/3)``.
_PREC = _EPS ** (1.0 / 3.0)


class TaskKernel(NamedTuple):
    """A task for the compiled laws.

    Attributes:
        rows: The tracked linear rows of the 6-row frame Jacobian (0-2), (m_lin,) int.
        pose: A pose task: the three angular rows follow the linear ones.
        frame_joint: Kernel index of the joint that carries the task frame (-1: the world).
        frame_rot: Rotation of the task frame in its joint frame, (3, 3).
        frame_pos: Position of the task frame in its joint frame, (3,) [m].
        R_desired: The desired orientation of a pose task, (3, 3) (updated in place).
        T: Sampling period [s].
    """

    rows: np.ndarray
    pose: bool
    frame_joint: int
    frame_rot: np.ndarray
    frame_pos: np.ndarray
    R_desired: np.ndarray
    T: float


class TaskLaw(NamedTuple):
    """The task of a task-space law and the inverse of its Jacobian.

    Attributes:
        task: The task (:class:`TaskKernel`).
        scale: ``jacobian_scale`` (the law inverts ``Jh = scale J``).
        exact: Exact inverse of a square Jh (else damped least squares).
        damping: lambda of the damped least-squares inverse.
    """

    task: TaskKernel
    scale: float
    exact: bool
    damping: float


@inner
def _theta_axis(i0: int, val: float, R: np.ndarray) -> tuple[float, np.ndarray]:  # pragma: no cover
    """Pinocchio's ``internal::compute_theta_axis`` (the log near a half turn)."""
    i1 = (i0 + 1) % 3
    i2 = (i0 + 2) % 3
    s = np.sqrt(val + _EPS + _EPS * _EPS) * (1.0 if R[i2, i1] >= R[i1, i2] else -1.0)
    axis = np.empty(3)
    axis[i0] = s / 2.0
    axis[i1] = 1.0 / (2.0 * s) * (R[i1, i0] + R[i0, i1])
    axis[i2] = 1.0 / (2.0 * s) * (R[i2, i0] + R[i0, i2])
    w = 1.0 / (2.0 * s) * (R[i2, i1] - R[i1, i2])
    norm = np.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    angle = 2.0 * np.arctan2(norm, w)
    for a in range(3):
        axis[a] /= norm
    return angle, axis


@njit(cache=True, error_model="numpy")
def log3(R_in: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """The SO(3) logarithm [rad], 3, as Pinocchio's ``log3`` (renormalised R, a Taylor
    expansion near 0, the diagonal near a half turn)."""
    R = np.empty((3, 3))
    c0 = np.sqrt(R_in[0, 0] ** 2 + R_in[1, 0] ** 2 + R_in[2, 0] ** 2)
    c1 = np.sqrt(R_in[0, 1] ** 2 + R_in[1, 1] ** 2 + R_in[2, 1] ** 2)
    for a in range(3):
        R[a, 0] = R_in[a, 0] / c0
        R[a, 1] = R_in[a, 1] / c1
    R[0, 2] = R[1, 0] * R[2, 1] - R[2, 0] * R[1, 1]
    R[1, 2] = R[2, 0] * R[0, 1] - R[0, 0] * R[2, 1]
    R[2, 2] = R[0, 0] * R[1, 1] - R[1, 0] * R[0, 1]
    x0 = R[1, 1] * R[2, 2] - R[2, 1] * R[1, 2]
    x1 = R[2, 1] * R[0, 2] - R[0, 1] * R[2, 2]
    x2 = R[0, 1] * R[1, 2] - R[1, 1] * R[0, 2]
    R[0, 0], R[1, 0], R[2, 0] = x0, x1, x2
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cos_value = (tr - 1.0) / 2.0
    out = np.empty(3)
    if cos_value >= -1.0 + _PREC:
        expansion = np.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
        if tr <= 3.0 - _PREC:
            theta = np.arccos(cos_value) if tr >= -1.0 + _PREC else np.pi - expansion
        else:
            theta = expansion
        a0 = 0.5 * (R[2, 1] - R[1, 2])
        a1 = 0.5 * (R[0, 2] - R[2, 0])
        a2 = 0.5 * (R[1, 0] - R[0, 1])
        if theta >= _PREC:
            t = theta / np.sin(theta)
        else:
            sq = a0 * a0 + a1 * a1 + a2 * a2
            t = 1.0 + sq / 6.0 + sq * sq * 3.0 / 40.0
        out[0], out[1], out[2] = t * a0, t * a1, t * a2
        return out
    v0 = 2.0 * R[0, 0] - tr + 1.0
    v1 = 2.0 * R[1, 1] - tr + 1.0
    v2 = 2.0 * R[2, 2] - tr + 1.0
    i0 = (0 if v0 >= v2 else 2) if v0 >= v1 else (1 if v1 >= v2 else 2)
    val = v0 if i0 == 0 else (v1 if i0 == 1 else v2)
    theta, axis = _theta_axis(i0, val, R)
    for a in range(3):
        out[a] = theta * axis[a]
    return out


@inner
def measure_task(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    task: TaskKernel, v_prev: np.ndarray, first: bool, J: np.ndarray, e: np.ndarray,
    ed: np.ndarray, edd: np.ndarray, A: np.ndarray,
) -> np.ndarray:  # fmt: skip  # pragma: no cover - compiled
    """Tick k's task measurement from ``x = [q, qd, ...]`` and row k of the desired path.

    Writes the task Jacobian J (m, n: the tracked linear rows, then the angular rows of a pose
    task), the errors ``e, ed, edd`` (m) and the measured task acceleration
    ``A = (V - v_prev) / T`` (0 on the first tick), and sets ``v_prev = V = J qd``.

    Returns:
        The tool position (3,) [m].
    """
    n = tree.parent.shape[0]
    q = x[:n]
    pf, Rf, J6 = frame_kinematics(q, task.frame_joint, task.frame_rot, task.frame_pos, tree)
    rows = task.rows
    m_lin = rows.shape[0]
    m = J.shape[0]
    if task.pose:
        Re = np.empty((3, 3))
        Rd = task.R_desired
        for a in range(3):
            for b in range(3):
                Re[a, b] = Rd[a, 0] * Rf[b, 0] + Rd[a, 1] * Rf[b, 1] + Rd[a, 2] * Rf[b, 2]
        eo = log3(Re)
    else:
        eo = np.zeros(3)
    for i in range(m):
        r = rows[i] if i < m_lin else 3 + (i - m_lin)
        V = 0.0
        for c in range(n):
            J[i, c] = J6[r, c]
            V += J6[r, c] * x[n + c]
        Ai = 0.0 if first else (V - v_prev[i]) / task.T
        v_prev[i] = V
        A[i] = Ai
        if i < m_lin:
            e[i] = X_d[k, r] - pf[r]
            ed[i] = V_d[k, r] - V
            edd[i] = A_d[k, r] - Ai
        else:
            e[i] = eo[i - m_lin]
            ed[i] = -V
            edd[i] = -Ai
    return pf


@njit(cache=True, error_model="numpy")
def task_signals(
    q: np.ndarray, qd: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray,
    tree: Tree, task: TaskKernel, v_prev: np.ndarray, first: bool, X: np.ndarray, e: np.ndarray,
    ed: np.ndarray, edd: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """:func:`measure_task` of every row of ``q, qd`` (N, n) against rows of the desired path:
    the tool position X (N, 3) and the errors ``e, ed, edd`` (N, m), the acceleration by the
    backward difference from ``v_prev`` (updated; 0 on the first row when ``first``)."""
    n = q.shape[1]
    m = e.shape[1]
    J = np.empty((m, n))
    A = np.empty(m)
    x = np.empty(2 * n)
    for j in range(q.shape[0]):
        for c in range(n):
            x[c] = q[j, c]
            x[n + c] = qd[j, c]
        pf = measure_task(j, x, X_d, V_d, A_d, tree, task, v_prev, first and j == 0, J, e[j],
                          ed[j], edd[j], A)  # fmt: skip
        for a in range(3):
            X[j, a] = pf[a]


@inner
def solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``A^-1 B`` by Gaussian elimination with partial pivoting (small square A)."""
    n = A.shape[0]
    M = A.copy()
    X = B.copy()
    k_cols = X.shape[1]
    for col in range(n):
        piv = col
        best = abs(M[col, col])
        for r in range(col + 1, n):
            if abs(M[r, col]) > best:
                best = abs(M[r, col])
                piv = r
        if piv != col:
            for c in range(n):
                M[col, c], M[piv, c] = M[piv, c], M[col, c]
            for c in range(k_cols):
                X[col, c], X[piv, c] = X[piv, c], X[col, c]
        d = M[col, col]
        for r in range(col + 1, n):
            f = M[r, col] / d
            if f != 0.0:
                for c in range(col, n):
                    M[r, c] -= f * M[col, c]
                for c in range(k_cols):
                    X[r, c] -= f * X[col, c]
    for col in range(n - 1, -1, -1):
        d = M[col, col]
        for c in range(k_cols):
            acc = X[col, c]
            for k in range(col + 1, n):
                acc -= M[col, k] * X[k, c]
            X[col, c] = acc / d
    return X


@inner
def gram(A: np.ndarray, rows: bool, damping2: float) -> np.ndarray:  # pragma: no cover
    """``A A^T + damping2 I`` (rows) or ``A^T A + damping2 I``, with plain loops."""
    m, n = A.shape
    k = m if rows else n
    G = np.empty((k, k))
    for i in range(k):
        for j in range(i, k):
            acc = 0.0
            if rows:
                for c in range(n):
                    acc += A[i, c] * A[j, c]
            else:
                for r in range(m):
                    acc += A[r, i] * A[r, j]
            G[i, j] = acc
            G[j, i] = acc
        G[i, i] += damping2
    return G


@inner
def transpose_apply(A: np.ndarray, B: np.ndarray) -> np.ndarray:  # pragma: no cover
    """``A^T B`` with plain loops."""
    m, n = A.shape
    k = B.shape[1]
    C = np.zeros((n, k))
    for r in range(m):
        for i in range(n):
            a = A[r, i]
            for j in range(k):
                C[i, j] += a * B[r, j]
    return C


@njit(cache=True, error_model="numpy", inline="always")
def inverse_apply(
    Jh: np.ndarray, rhs: np.ndarray, exact: bool, damping: float
) -> np.ndarray:  # pragma: no cover - compiled
    """``Jh^-1 rhs`` (exact) or the damped least-squares ``Jh^+ rhs``."""
    if exact:
        return solve(Jh, rhs)
    return damped_apply(Jh, rhs, damping)


# A kernel called from another kernel with a constant argument (``True``, ``0``) is compiled
# once per constant (numba types it as a literal): the calls below pass variables, not
# constants, so that each kernel is compiled once (it saves about a second of the first run).
# inverse_apply and damped_apply are inlined into the laws that call them (numba IR): they only
# pick and chain the kernels below, and compiled apart each would be a library whose
# optimisation and machine code repeat those of the kernels it calls.
@njit(cache=True, error_model="numpy", inline="always")
def damped_apply(
    Jh: np.ndarray, rhs: np.ndarray, damping: float
) -> np.ndarray:  # pragma: no cover - compiled
    """The damped least-squares ``Jh^+ rhs``."""
    m, n = Jh.shape
    lam2 = damping * damping
    rows = m <= n  # a variable, not a literal: one compilation of gram
    if rows:
        return transpose_apply(Jh, solve(gram(Jh, rows, lam2), rhs))
    return solve(gram(Jh, rows, lam2), transpose_apply(Jh, rhs))


@njit(cache=True, error_model="numpy")
def smallest_singular_value(J: np.ndarray) -> float:  # pragma: no cover - compiled
    """The smallest of the ``min(m, n)`` singular values of J, by one-sided Jacobi.

    The rows (or, for a tall J, the columns) are rotated in pairs until they are orthogonal
    (Hestenes); the singular values are then their norms, to full relative accuracy. For the
    small Jacobians here this costs a fraction of LAPACK's SVD called from compiled code.
    """
    m, n = J.shape
    k, length = (m, n) if m <= n else (n, m)
    A = np.empty((k, length))
    for i in range(k):
        for c in range(length):
            A[i, c] = J[i, c] if m <= n else J[c, i]
    for _ in range(60):
        rotated = False
        for p in range(k - 1):
            for q in range(p + 1, k):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for c in range(length):
                    alpha += A[p, c] * A[p, c]
                    beta += A[q, c] * A[q, c]
                    gamma += A[p, c] * A[q, c]
                if gamma == 0.0 or abs(gamma) <= 1e-15 * np.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / np.sqrt(1.0 + t * t)
                sn = cs * t
                for c in range(length):
                    ap = A[p, c]
                    A[p, c] = cs * ap - sn * A[q, c]
                    A[q, c] = sn * ap + cs * A[q, c]
        if not rotated:
            break
    smallest = np.inf
    for i in range(k):
        norm2 = 0.0
        for c in range(length):
            norm2 += A[i, c] * A[i, c]
        smallest = min(smallest, norm2)
    return np.sqrt(smallest)


@njit(cache=True, error_model="numpy")
def scaled(J: np.ndarray, scale: float) -> np.ndarray:  # pragma: no cover - compiled
    """``scale J``, a new array."""
    Jh = np.empty_like(J)
    for i in range(J.shape[0]):
        for c in range(J.shape[1]):
            Jh[i, c] = scale * J[i, c]
    return Jh
