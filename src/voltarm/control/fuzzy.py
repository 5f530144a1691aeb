"""The adaptive fuzzy estimator of the paper (section 4, eqs. 21-29): its sets, its rules and
consequents, and its compiled inference and update (numba), which the paper's law
(:mod:`voltarm.control.fuzzy_task_space`) calls.

One fuzzy system per motor i. Each has k inputs ``u_i = (u_i1, ..., u_ik)`` (k = 3 in the paper:
``e_i, ed_i, edd_i``) with two Gaussian sets per input (eq. 21 and Fig. 1),

    mu_N(u) = exp(-((u + c) / sigma)^2),     mu_P(u) = exp(-((u - c) / sigma)^2),

2^k rules (all N/P combinations; the paper's "9" in eqs. 22, 27-29 is a typo for 8), product
inference (eq. 24), singleton consequents ``ybar_i^l`` and center-average defuzzification (eq. 23):

    z_i^l = prod_j mu_{A_j^l}(u_ij),      f_i = sum_l ybar_i^l z_i^l / sum_l z_i^l.

The normalised strengths ``w_i^l = z_i^l / sum_l z_i^l`` are computed in the log domain (a
softmax of ``log z``, :func:`normalised_weights`): far from every center all ``z`` underflow to 0
and the plain quotient is 0/0. The gradient update of eq. 29 (:func:`adapt`) is
``ybar_i^l += alpha * w_i^l * s_i``, where ``s_i`` stands for ``(Jh^-1 (edd + kd ed + kp e))_i``,
the paper's substitute for the unknown estimation error.

Rule ``l`` (0 <= l < 2^k) takes set P for input j when bit ``k - 1 - j`` of l is 1, else N: rule 0
is (N, N, N), rule 2^k - 1 is (P, P, P).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit
from pydantic import PositiveFloat, model_validator

from voltarm.errors import ParameterError
from voltarm.validation import StrictModel

FloatArray = np.ndarray


class MembershipSet(StrictModel):
    """The two Gaussian sets of one input: N at ``-center``, P at ``+center``, width ``width``.

    A bare number ``c`` means ``center = width = c``.
    """

    center: PositiveFloat
    width: PositiveFloat

    @model_validator(mode="before")
    @classmethod
    def _from_number(cls, data: Any) -> Any:
        if isinstance(data, int | float) and not isinstance(data, bool):
            return {"center": data, "width": data}
        return data


class Memberships(StrictModel):
    """Membership sets of the three inputs (defaults of docs/controller.md, task-space units)."""

    e: MembershipSet = MembershipSet(center=0.1, width=0.1)  # [m]
    ed: MembershipSet = MembershipSet(center=0.5, width=0.5)  # [m/s]
    edd: MembershipSet = MembershipSet(center=5.0, width=5.0)  # [m/s^2]


def rule_table(k: int) -> FloatArray:
    """``bits[l, j] = 1`` when rule l uses set P for input j, (2^k, k)."""
    rules = np.arange(2**k)[:, None]
    shifts = np.arange(k - 1, -1, -1)[None, :]
    return ((rules >> shifts) & 1).astype(float)


class AdaptiveFuzzyEstimator:
    """A bank of n adaptive fuzzy systems with k inputs each: their sets, rule table and
    consequents (the inference and the update are compiled: :func:`normalised_weights`,
    :func:`centre_average`, :func:`adapt`).

    Args:
        n_outputs: Number of fuzzy systems (motors), n.
        centers: Set center ``c_j > 0`` per input, length k (N at ``-c_j``, P at ``+c_j``).
        widths: Gaussian width ``sigma_j > 0`` per input, length k.
        alpha: Adaptation gain of eq. 29 (``alpha = 0`` freezes the consequents).
        initial_consequents: ``ybar(0)``: a scalar, or an (n, 2^k) array.

    Raises:
        ValueError: On non-positive centers or widths, mismatched lengths, or negative alpha.
    """

    def __init__(
        self,
        n_outputs: int,
        centers: Sequence[float] | FloatArray,
        widths: Sequence[float] | FloatArray,
        alpha: float,
        initial_consequents: float | FloatArray = 0.0,
    ) -> None:
        c = np.asarray(centers, dtype=float)
        sigma = np.asarray(widths, dtype=float)
        if c.ndim != 1 or c.shape != sigma.shape or c.size == 0:
            raise ParameterError(
                f"centers {c.shape} and widths {sigma.shape} must be equal 1-D shapes"
            )
        if np.any(c <= 0) or np.any(sigma <= 0) or not np.all(np.isfinite([*c, *sigma])):
            raise ParameterError("membership centers and widths must be positive and finite")
        if alpha < 0 or not np.isfinite(alpha):
            raise ParameterError(f"alpha must be >= 0, got {alpha}")
        self.n = int(n_outputs)
        self.k = int(c.size)
        self.n_rules = 2**self.k
        self.centers = c
        self.widths = sigma
        self.alpha = float(alpha)
        self.rule_bits = rule_table(self.k)
        ybar0 = np.broadcast_to(
            np.asarray(initial_consequents, dtype=float), (self.n, self.n_rules)
        )
        self._ybar0 = ybar0.copy()
        self.ybar = self._ybar0.copy()

    def reset(self) -> None:
        """Restore the initial consequents."""
        self.ybar[:] = self._ybar0


# The three are inlined into the law that calls them (numba IR), not compiled apart: apart they
# cost about 0.6 s more of the first run's compilation, inlined 0.3 s.
@njit(cache=True, error_model="numpy", inline="always")
def normalised_weights(
    u: np.ndarray, centers: np.ndarray, inv_sigma: np.ndarray, bits: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``w^l = z^l / sum_l z^l`` of one fuzzy system with the three inputs ``u`` (eqs. 21, 24),
    from ``log z^l`` less its largest value, into ``out`` (rules,).

    Args:
        centers, inv_sigma: ``c_j`` and ``1 / sigma_j`` of the three inputs.
        bits: The rule table transposed, (3, rules) (:func:`rule_table`).
    """
    base = 0.0
    d0 = d1 = d2 = 0.0
    for j in range(3):
        ln = -(((u[j] + centers[j]) * inv_sigma[j]) ** 2)
        lp = -(((u[j] - centers[j]) * inv_sigma[j]) ** 2)
        base += ln
        if j == 0:
            d0 = lp - ln
        elif j == 1:
            d1 = lp - ln
        else:
            d2 = lp - ln
    n_rules = bits.shape[1]
    top = -np.inf
    for rule in range(n_rules):
        val = base + d0 * bits[0, rule] + d1 * bits[1, rule] + d2 * bits[2, rule]
        out[rule] = val
        top = max(top, val)
    total = 0.0
    for rule in range(n_rules):
        out[rule] = np.exp(out[rule] - top)
        total += out[rule]
    for rule in range(n_rules):
        out[rule] /= total


@njit(cache=True, error_model="numpy", inline="always")
def centre_average(ybar: np.ndarray, w: np.ndarray) -> float:  # pragma: no cover - compiled
    """``f = sum_l ybar^l w^l`` (eq. 23) of one fuzzy system."""
    f = 0.0
    for rule in range(w.shape[0]):
        f += ybar[rule] * w[rule]
    return f


@njit(cache=True, error_model="numpy", inline="always")
def adapt(
    ybar: np.ndarray, w: np.ndarray, s: np.ndarray, v: np.ndarray, alpha: float,
    v_limit: np.ndarray, anti_windup: bool,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """Eq. 29 for every system i: ``ybar_i^l += alpha w_i^l s_i``, in place.

    With ``anti_windup``, a system whose commanded voltage ``v_i`` is at or beyond its limit
    and whose ``s_i`` would drive it further does not adapt (conditional integration), and every
    consequent is kept within ``±v_limit_i`` (a projection).

    Args:
        ybar: The consequents, (n, rules). w: The tick's normalised strengths, (n, rules).
        s: The adaptation signal, (n,). v: The tick's commanded voltage, (n,).
    """
    for i in range(w.shape[0]):
        si = s[i]
        if anti_windup:
            vi = v[i]
            if (vi >= v_limit[i] and si > 0.0) or (vi <= -v_limit[i] and si < 0.0):
                si = 0.0  # conditional integration: no step into saturation
        for rule in range(w.shape[1]):
            ybar[i, rule] += alpha * si * w[i, rule]
            if anti_windup:  # projection: a consequent beyond the amplifier is wind-up
                ybar[i, rule] = min(max(ybar[i, rule], -v_limit[i]), v_limit[i])
