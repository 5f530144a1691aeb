"""The estimator's premise in the linearised loop: what its learned consequents feed back, how
far that feedback may grow, and how measurement noise makes it drift.

**Sensitivity.** With normalised product weights ``w_l(u) = prod_j p_j(u_j)``, ``p_P(u) =
1 / (1 + exp(-4 c u / sigma^2))`` (the P set's share against the N set's, for Gaussian sets at
``±c`` of width ``sigma``) and ``p_N = 1 - p_P``, the estimator's output ``f_i = sum_l ybar_il
w_l(u_i)`` changes with its inputs by

    G_ij = d f_i / d u_ij = sum_l ybar_il w_l (4 c_j / sigma_j^2) (p_N if rule l takes P else -p_P)

At ``u = 0`` this is ``D_ij c_j / sigma_j^2`` with ``D_ij`` the mean consequent of the rules that
take input j's P set minus that of the rules that take N: the *spread* the estimator has
learned along that input, over the set's width.

**Drift.** The update (29), ``ybar_l += alpha w_l s``, moves G by ``alpha s sum_l w_l dw_l/du =
(alpha / 2) s d(w2)/du``, to first order in u ``alpha c^2 / (2 sigma^4) s u`` per tick: wherever
the adaptation's error s and the premise input u are correlated, the learned feedback grows.
Measurement noise enters both at once (``s`` holds ``K edd`` and ``edd`` is the input, with the
noise of the velocity over T in each), so ``E[s u] > 0`` and the spread grows steadily whatever
the tracking: the parameter drift of adaptive control under noise (Ioannou and Sun, *Robust
Adaptive Control*, ch. 8). Its rate follows from the covariance of the linearised loop driven by
the noise (:func:`noise_effects`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg

from voltarm.analysis.loop_model import LoopModel, law_matrices

FloatArray = np.ndarray

#: The learned premise feedback may grow by this factor before the loop does; else ``at risk``
#: (and ``gains: auto`` widens its sets to keep it, rule 8).
PREMISE_MARGIN = 1.5


def sensitivity(
    centers: FloatArray,
    widths: FloatArray,
    bits: FloatArray,
    ybar: FloatArray,
    u: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """``G`` (n, 3) and ``w2 = sum_l w_l^2`` (n,) of the estimator at premise ``u`` (n, 3;
    default the centre).

    Args:
        centers, widths: c and sigma of the three inputs, (3,).
        bits: Rule table, 1 where rule l takes input j's P set, (rules, 3).
        ybar: The consequents [V], (n, rules).
    """
    c = np.asarray(centers, dtype=float)
    sg = np.asarray(widths, dtype=float)
    bits = np.asarray(bits, dtype=float)
    ybar = np.asarray(ybar, dtype=float)
    n = ybar.shape[0]
    u = np.zeros((n, 3)) if u is None else np.asarray(u, dtype=float)
    slope = 4.0 * c / sg**2
    p_pos = 1.0 / (1.0 + np.exp(-np.clip(slope * u, -700.0, 700.0)))
    p_neg = 1.0 - p_pos
    G = np.zeros((n, 3))
    w2 = np.zeros(n)
    for i in range(n):
        w = np.prod(np.where(bits == 1.0, p_pos[i], p_neg[i]), axis=1)
        w2[i] = float(np.sum(w**2))
        for j in range(3):
            dw = w * slope[j] * np.where(bits[:, j] == 1.0, p_neg[i, j], -p_pos[i, j])
            G[i, j] = float(ybar[i] @ dw)
    return G, w2


def learned_signs(model: LoopModel) -> FloatArray:
    """The sign with which each motor's spread grows (that of ``E[s_i u_i]``): ``K_ii`` for a
    task premise (motor i's inputs are task coordinate i), + for a joint premise."""
    if model.gains.joint_premise:
        return np.ones(model.n)
    K, _, _ = law_matrices(model.Jt, model.gains)
    signs = np.sign(np.diag(K))
    return np.where(signs == 0.0, 1.0, signs)


def spread_premise(model: LoopModel, spread: FloatArray, j: int) -> FloatArray:
    """``G`` of consequents spread by ``spread`` [V] (n,) along input j alone, in the direction
    the adaptation learns (:func:`learned_signs`)."""
    g = model.gains
    G = np.zeros((model.n, 3))
    G[:, j] = (
        learned_signs(model) * np.asarray(spread, dtype=float) * g.centers[j] / g.widths[j] ** 2
    )
    return G


@dataclass(frozen=True)
class NoiseEffects:
    """What measurement noise does to the linearised loop, in steady state.

    Attributes:
        voltage_std: The commanded voltage's standard deviation per motor [V], (n,).
        drift: The mean change of the learned feedback ``G`` per tick, (n, 3).
    """

    voltage_std: FloatArray
    drift: FloatArray


def noise_effects(model: LoopModel, noise_q: float, noise_qd: float) -> NoiseEffects | None:
    """The steady covariance of the loop under white measurement noise of standard deviation
    ``noise_q`` on q and ``noise_qd`` on qd (an encoder's quantisation step Q counts as
    ``Q / sqrt(12)`` on q), from the discrete Lyapunov equation ``X = M X M^T + N W N^T``; None
    when the loop does not decay (there is no steady state).
    """
    n = model.n
    M = model.matrix()
    radius = float(np.max(np.abs(np.linalg.eigvals(M)))) if M.size else 0.0
    if not radius < 1.0:
        return None
    W = np.diag(np.r_[np.full(n, noise_q**2), np.full(n, noise_qd**2)])
    N = model.noise_input()
    X = scipy.linalg.solve_discrete_lyapunov(M, N @ W @ N.T)
    Fz, Fw = model.voltage_rows()
    var_v = np.einsum("ij,jk,ik->i", Fz, X, Fz) + np.einsum("ij,jk,ik->i", Fw, W, Fw)
    Sz, Sw = model.s_rows()
    g = model.gains
    drift = np.zeros((n, 3))
    for j in range(3):
        Uz, Uw = model.input_rows(j)
        cov = np.einsum("ij,jk,ik->i", Sz, X, Uz) + np.einsum("ij,jk,ik->i", Sw, W, Uw)
        drift[:, j] = g.alpha * g.centers[j] ** 2 / (2.0 * g.widths[j] ** 4) * cov
    return NoiseEffects(np.sqrt(np.maximum(var_v, 0.0)), drift)


def time_to_growth(
    model: LoopModel, rate: FloatArray, t0: float, t1: float, samples: int = 32
) -> float | None:
    """The first time in ``[t0, t1]`` at which the loop with the learned feedback
    ``G(t) = G(t0) + rate (t - t0) / T`` grows (spectral radius > 1), or None.

    Args:
        model: The loop with ``premise = G(t0)``.
        rate: The change of G per tick, (n, 3).
        t0, t1: The interval [s].
    """
    G0 = np.zeros((model.n, 3)) if model.premise is None else np.asarray(model.premise)
    rate = np.asarray(rate, dtype=float)
    if t1 <= t0 or not np.any(rate):
        return None

    def grows(t: float) -> bool:
        G = G0 + rate * (t - t0) / model.T
        return replace(model, premise=G, _cache={}).radius() > 1.0

    times = np.linspace(t0, t1, samples + 1)
    previous = t0
    for t in times[1:]:
        if grows(float(t)):
            lo, hi = previous, float(t)
            for _ in range(16):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if grows(mid) else (mid, hi)
            return hi
        previous = float(t)
    return None
