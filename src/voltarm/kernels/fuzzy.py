"""The compiled tick of the paper's controller for position tasks (numba).

:class:`voltarm.control.FuzzyTaskSpaceController` calls :func:`fuzzy_position_tick` when its task
is a position task (all or some of x, y, z); it computes exactly what the controller's Python
path computes (eqs. 16, 23, 24, 29, the damped least-squares inverse and the null-space term), in
one compiled call. The tests compare the two paths.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voltarm.kernels.rigid_body import frame_kinematics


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
def _inverse_apply(
    Jh: np.ndarray, rhs: np.ndarray, exact: bool, damping: float
) -> np.ndarray:  # pragma: no cover - compiled
    """``Jh^-1 rhs`` (exact) or the damped least-squares ``Jh^+ rhs``."""
    m, n = Jh.shape
    if exact:
        return _solve(Jh, rhs)
    lam2 = damping * damping
    if m <= n:
        G = Jh @ Jh.T
        for i in range(m):
            G[i, i] += lam2
        return Jh.T @ _solve(G, rhs)
    G = Jh.T @ Jh
    for i in range(n):
        G[i, i] += lam2
    return _solve(G, Jh.T @ rhs)


@njit(cache=True, error_model="numpy")
def fuzzy_position_tick(
    q: np.ndarray,
    qd: np.ndarray,
    x_d: np.ndarray,
    v_d: np.ndarray,
    a_d: np.ndarray,
    rows: np.ndarray,
    frame_joint: int,
    frame_rot: np.ndarray,
    frame_pos: np.ndarray,
    parent: np.ndarray,
    jtype: np.ndarray,
    axis: np.ndarray,
    rot: np.ndarray,
    pos: np.ndarray,
    state: np.ndarray,
    v_prev: np.ndarray,
    T: float,
    kp: float,
    kd: float,
    scale: float,
    exact: bool,
    damping: float,
    joint_premise: bool,
    centers: np.ndarray,
    inv_sigma: np.ndarray,
    bits: np.ndarray,
    ybar: np.ndarray,
    alpha: float,
    k_null: float,
    q_null: np.ndarray,
    v_out: np.ndarray,
    X_out: np.ndarray,
    e_out: np.ndarray,
    ed_out: np.ndarray,
    edd_out: np.ndarray,
    s_out: np.ndarray,
    f_out: np.ndarray,
    ybar_out: np.ndarray,
) -> float:  # pragma: no cover - compiled
    """One tick of eq. 16 with the estimator and the update of eq. 29; returns the smallest
    singular value of the task Jacobian. ``state[0]`` is 1 before the first tick."""
    n = q.shape[0]
    m = rows.shape[0]
    pf, _, J6 = frame_kinematics(
        q, frame_joint, frame_rot, frame_pos, parent, jtype, axis, rot, pos
    )
    J = np.empty((m, n))
    for i in range(m):
        J[i] = J6[rows[i]]
    V = J @ qd
    first = state[0] > 0.5
    e = np.empty(m)
    ed = np.empty(m)
    edd = np.empty(m)
    rhs = np.empty((m, 5 if joint_premise else 2))
    for i in range(m):
        r = rows[i]
        A = 0.0 if first else (V[i] - v_prev[i]) / T
        e[i] = x_d[r] - pf[r]
        ed[i] = v_d[r] - V[i]
        edd[i] = a_d[r] - A
        pd = kd * ed[i] + kp * e[i]
        rhs[i, 0] = a_d[r] + pd
        rhs[i, 1] = edd[i] + pd
        if joint_premise:
            rhs[i, 2] = e[i]
            rhs[i, 3] = ed[i]
            rhs[i, 4] = edd[i]
        v_prev[i] = V[i]
    if first:
        state[0] = 0.0
        if k_null > 0.0 and state[1] > 0.5:
            q_null[:] = q
            state[1] = 0.0
    Jh = scale * J
    sol = _inverse_apply(Jh, rhs, exact, damping)
    n_rules = bits.shape[1]
    for i in range(n):
        if joint_premise:
            u0, u1, u2 = sol[i, 2], sol[i, 3], sol[i, 4]
        else:
            u0, u1, u2 = e[i], ed[i], edd[i]
        un = np.array([u0, u1, u2])
        base = 0.0
        diff = np.empty(3)
        for j in range(3):
            ln = -(((un[j] + centers[j]) * inv_sigma[j]) ** 2)
            lp = -(((un[j] - centers[j]) * inv_sigma[j]) ** 2)
            base += ln
            diff[j] = lp - ln
        lz = np.empty(n_rules)
        top = -np.inf
        for rule in range(n_rules):
            val = base
            for j in range(3):
                val += diff[j] * bits[j, rule]
            lz[rule] = val
            if val > top:
                top = val
        total = 0.0
        for rule in range(n_rules):
            lz[rule] = np.exp(lz[rule] - top)
            total += lz[rule]
        f = 0.0
        for rule in range(n_rules):
            lz[rule] /= total
            f += ybar[i, rule] * lz[rule]
            ybar_out[i, rule] = ybar[i, rule]
        s = sol[i, 1]
        if alpha != 0.0:
            for rule in range(n_rules):
                ybar[i, rule] += alpha * s * lz[rule]
        v_out[i] = sol[i, 0] + f
        s_out[i] = s
        f_out[i] = f
    if k_null > 0.0:
        P = _inverse_apply(Jh, Jh, False, damping)
        for i in range(n):
            acc = 0.0
            for k in range(n):
                nk = (1.0 if i == k else 0.0) - P[i, k]
                acc += nk * k_null * (q_null[k] - q[k])
            v_out[i] += acc
    X_out[:] = pf
    e_out[:] = e
    ed_out[:] = ed
    edd_out[:] = edd
    sv = np.linalg.svd(J)[1]
    return sv[sv.shape[0] - 1]
