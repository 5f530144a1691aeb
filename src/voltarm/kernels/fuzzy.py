"""The compiled tick of the paper's controller (numba), for position and pose tasks.

:class:`voltarm.control.FuzzyTaskSpaceController` calls :func:`fuzzy_tick` (eqs. 16, 23, 24,
29, the damped least-squares inverse, the voltage scale ``Sigma`` and the null-space term), in
one compiled call; the task measurement is :func:`voltarm.kernels.task.measure_task`. The
compiled closed loop (:mod:`voltarm.kernels.loop`) calls the same function at every tick. The
tests compare it with the Python path.

The parameters, the controller's state and the per-tick record travel as named tuples
(:class:`FuzzyParams`, :class:`FuzzyState`, :class:`FuzzyLog`); the tick writes row k of every
array of the record.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from voltarm.kernels.rigid_body import Tree
from voltarm.kernels.task import TaskKernel, measure_task

__all__ = ["TaskKernel", "measure_task"]


class FuzzyParams(NamedTuple):
    """Constant parameters of the tick.

    Attributes:
        task: The task (position or pose) and the sampling period.
        kp: Position gain [1/s^2].
        kd: Velocity gain [1/s].
        scale: ``jacobian_scale`` (``Jh = scale J``).
        exact: Exact inverse of a square Jh (else damped least squares).
        damping: lambda of the damped least-squares inverse.
        joint_premise: The fuzzy premise is ``Jh^-1 (e, ed, edd)`` (else ``(e, ed, edd)``).
        centers: Membership centers of the three inputs, (3,).
        inv_sigma: Inverse membership widths, (3,).
        bits: Rule table, 1 where rule l uses the P set of input j, (3, rules).
        alpha: Adaptation gain of eq. 29.
        k_null: Null-space posture gain (0: off).
        d_null: Null-space damping gain.
        vscale: The voltage scale ``Sigma`` [V s^2/rad] (the identity in the paper's law), (n, n).
        v_limit: The amplifier's limits [V], (n,): with ``anti_windup`` a joint whose commanded
            voltage is at or beyond its limit does not adapt in the direction that drives it
            further (conditional integration).
        anti_windup: Whether the estimator stops adapting into saturation.
    """

    task: TaskKernel
    kp: float
    kd: float
    scale: float
    exact: bool
    damping: float
    joint_premise: bool
    centers: np.ndarray
    inv_sigma: np.ndarray
    bits: np.ndarray
    alpha: float
    k_null: float
    d_null: float
    vscale: np.ndarray
    v_limit: np.ndarray
    anti_windup: bool


class FuzzyState(NamedTuple):
    """What the controller carries from tick to tick (updated in place).

    Attributes:
        flags: ``[first tick pending, posture still to take from q]`` as 1.0 / 0.0, (2,).
        v_prev: The previous task velocity, (m,) [m/s].
        ybar: The consequents ``ybar_i^l`` [V], (n, rules).
        q_null: The null-space posture, (n,) [rad].
    """

    flags: np.ndarray
    v_prev: np.ndarray
    ybar: np.ndarray
    q_null: np.ndarray


class FuzzyLog(NamedTuple):
    """The per-tick record; the tick writes row k of each array.

    Attributes:
        v_cmd: Commanded voltage [V], (N, n). X: Task position [m], (N, 3).
        e, ed, edd: Task errors, (N, m). s: Sliding variable, (N, n).
        f: Estimator output [V], (N, n). ybar: Consequents used at the tick [V], (N, n, rules).
        sigma_min: Smallest singular value of the task Jacobian, (N,).
    """

    v_cmd: np.ndarray
    X: np.ndarray
    e: np.ndarray
    ed: np.ndarray
    edd: np.ndarray
    s: np.ndarray
    f: np.ndarray
    ybar: np.ndarray
    sigma_min: np.ndarray


@njit(cache=True, error_model="numpy")
def _solve(A: np.ndarray, B: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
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


@njit(cache=True, error_model="numpy")
def _gram(A: np.ndarray, rows: bool, damping2: float) -> np.ndarray:  # pragma: no cover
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


@njit(cache=True, error_model="numpy")
def _transpose_apply(A: np.ndarray, B: np.ndarray) -> np.ndarray:  # pragma: no cover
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


@njit(cache=True, error_model="numpy")
def _inverse_apply(
    Jh: np.ndarray, rhs: np.ndarray, exact: bool, damping: float
) -> np.ndarray:  # pragma: no cover - compiled
    """``Jh^-1 rhs`` (exact) or the damped least-squares ``Jh^+ rhs``."""
    if exact:
        return _solve(Jh, rhs)
    return _damped_apply(Jh, rhs, damping)


# A kernel called from another kernel with a constant argument (``True``, ``0``) is compiled
# once per constant (numba types it as a literal): the calls below pass variables, not
# constants, so that each kernel is compiled once (it saves about a second of the first run).
@njit(cache=True, error_model="numpy")
def _damped_apply(
    Jh: np.ndarray, rhs: np.ndarray, damping: float
) -> np.ndarray:  # pragma: no cover - compiled
    """The damped least-squares ``Jh^+ rhs``."""
    m, n = Jh.shape
    lam2 = damping * damping
    rows = m <= n  # a variable, not a literal: one compilation of _gram
    if rows:
        return _transpose_apply(Jh, _solve(_gram(Jh, rows, lam2), rhs))
    return _solve(_gram(Jh, rows, lam2), _transpose_apply(Jh, rhs))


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
def fuzzy_tick(
    k: int,
    x: np.ndarray,
    X_d: np.ndarray,
    V_d: np.ndarray,
    A_d: np.ndarray,
    tree: Tree,
    prm: FuzzyParams,
    st: FuzzyState,
    log: FuzzyLog,
) -> None:  # pragma: no cover - compiled
    """Tick k: eq. 16 with the estimator, then the update of eq. 29, into row k of ``log``.

    Args:
        k: The tick; the desired path is read from row k of ``X_d, V_d, A_d`` (3 columns).
        x: The measured state ``[q, qd, ...]``.
        tree: The controller's kinematic model (its inertias are not used).
        prm: The parameters.
        st: The state, updated.
        log: The record; row k of each array is written.
    """
    n = tree.parent.shape[0]
    m = log.e.shape[1]
    first = st.flags[0] > 0.5
    J = np.empty((m, n))
    A = np.empty(m)
    pf = measure_task(k, x, X_d, V_d, A_d, tree, prm.task, st.v_prev, first, J, log.e[k],
                      log.ed[k], log.edd[k], A)  # fmt: skip
    for a in range(3):
        log.X[k, a] = pf[a]
    log.sigma_min[k] = smallest_singular_value(J)
    fuzzy_law(k, x, J, A_d, first, prm, st, log)


@njit(cache=True, error_model="numpy")
def fuzzy_law(
    k: int, x: np.ndarray, J: np.ndarray, A_d: np.ndarray, first: bool, prm: FuzzyParams,
    st: FuzzyState, log: FuzzyLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The paper's law given tick k's measurement: the task errors in row k of ``log.e, ed,
    edd``, the task Jacobian J (m, n, unscaled) at the measured ``x = [q, qd, ...]``, and the
    desired acceleration ``A_d`` (row k). Writes ``v_cmd, s, f, ybar`` of row k and updates the
    consequents (eq. 29), except, with ``prm.anti_windup``, those of a joint whose commanded
    voltage is at its limit and whose ``s`` would drive it further; on the first tick
    (``first``) it takes the posture from q."""
    n = J.shape[1]
    m = J.shape[0]
    q = x[:n]
    n_rhs = 5 if prm.joint_premise else 2
    m_lin = prm.task.rows.shape[0]
    Jh = np.empty((m, n))
    rhs = np.empty((m, n_rhs))
    kp, kd = prm.kp, prm.kd
    for i in range(m):
        for c in range(n):
            Jh[i, c] = prm.scale * J[i, c]
        e, ed, edd = log.e[k, i], log.ed[k, i], log.edd[k, i]
        pd = kd * ed + kp * e
        a_des = A_d[k, prm.task.rows[i]] if i < m_lin else 0.0
        rhs[i, 0] = a_des + pd
        rhs[i, 1] = edd + pd
        if prm.joint_premise:
            rhs[i, 2] = e
            rhs[i, 3] = ed
            rhs[i, 4] = edd
    if first:
        st.flags[0] = 0.0
        if (prm.k_null > 0.0 or prm.d_null > 0.0) and st.flags[1] > 0.5:
            for i in range(q.shape[0]):  # a loop: a slice copy compiles numba's shape error
                st.q_null[i] = q[i]
            st.flags[1] = 0.0
    sol = _inverse_apply(Jh, rhs, prm.exact, prm.damping)
    centers, inv_sigma, bits, ybar = prm.centers, prm.inv_sigma, prm.bits, st.ybar
    n_rules = bits.shape[1]
    all_weights = np.empty((n, n_rules))
    for i in range(n):
        weights = all_weights[i]
        base = 0.0
        d0 = d1 = d2 = 0.0
        for j in range(3):
            if prm.joint_premise:
                u = sol[i, 2 + j]
            elif j == 0:
                u = log.e[k, i]
            elif j == 1:
                u = log.ed[k, i]
            else:
                u = log.edd[k, i]
            ln = -(((u + centers[j]) * inv_sigma[j]) ** 2)
            lp = -(((u - centers[j]) * inv_sigma[j]) ** 2)
            base += ln
            if j == 0:
                d0 = lp - ln
            elif j == 1:
                d1 = lp - ln
            else:
                d2 = lp - ln
        top = -np.inf
        for rule in range(n_rules):
            val = base + d0 * bits[0, rule] + d1 * bits[1, rule] + d2 * bits[2, rule]
            weights[rule] = val
            top = max(top, val)
        total = 0.0
        for rule in range(n_rules):
            weights[rule] = np.exp(weights[rule] - top)
            total += weights[rule]
        f = 0.0
        for rule in range(n_rules):
            weights[rule] /= total
            f += ybar[i, rule] * weights[rule]
            log.ybar[k, i, rule] = ybar[i, rule]
        s = 0.0
        u0 = 0.0
        for c in range(n):
            s += prm.vscale[i, c] * sol[c, 1]
            u0 += prm.vscale[i, c] * sol[c, 0]
        log.v_cmd[k, i] = u0 + f
        log.s[k, i] = s
        log.f[k, i] = f
    if prm.k_null > 0.0 or prm.d_null > 0.0:
        P = _damped_apply(Jh, Jh, prm.damping)
        posture = np.empty(n)
        for i in range(n):
            acc = 0.0
            for c in range(n):
                nk = (1.0 if i == c else 0.0) - P[i, c]
                acc += nk * prm.k_null * (st.q_null[c] - q[c]) - nk * prm.d_null * x[n + c]
            posture[i] = acc
        for i in range(n):
            acc = 0.0
            for c in range(n):
                acc += prm.vscale[i, c] * posture[c]
            log.v_cmd[k, i] += acc
    if prm.alpha != 0.0:
        for i in range(n):
            s = log.s[k, i]
            if prm.anti_windup:
                v = log.v_cmd[k, i]
                if (v >= prm.v_limit[i] and s > 0.0) or (v <= -prm.v_limit[i] and s < 0.0):
                    s = 0.0  # conditional integration: no step into saturation
            for rule in range(n_rules):
                ybar[i, rule] += prm.alpha * s * all_weights[i, rule]
                if prm.anti_windup:  # projection: a consequent beyond the amplifier is wind-up
                    ybar[i, rule] = min(max(ybar[i, rule], -prm.v_limit[i]), prm.v_limit[i])


@njit(cache=True, error_model="numpy")
def fuzzy_step(
    x: np.ndarray, path: np.ndarray, tree: tuple, prm: tuple, st: tuple, log: tuple
) -> None:  # pragma: no cover - compiled
    """:func:`fuzzy_tick` at row 0, for a call from Python: the named tuples come as
    plain tuples (cheaper to pass) and ``path`` stacks ``X_d, V_d, A_d`` as (3, 1, 3)."""
    fuzzy_tick(0, x, path[0], path[1], path[2], Tree(*tree), FuzzyParams(*prm),
                        FuzzyState(*st), FuzzyLog(*log))  # fmt: skip


@njit(cache=True, error_model="numpy")
def fuzzy_law_step(
    x: np.ndarray,
    J: np.ndarray,
    path: np.ndarray,
    first: bool,
    prm: tuple,
    st: tuple,
    log: tuple,
) -> None:  # pragma: no cover - compiled
    """:func:`fuzzy_law` at row 0, for a call from Python with a measurement from elsewhere
    (Pinocchio, for joints the kernels do not know); the named tuples as plain tuples."""
    fuzzy_law(0, x, J, path[2], first, FuzzyParams(*prm), FuzzyState(*st), FuzzyLog(*log))
