"""The adaptive fuzzy estimator of the paper (section 4, eqs. 21-29).

One fuzzy system per motor i. Each has k inputs ``u_i = (u_i1, ..., u_ik)`` (k = 3 in the paper:
``e_i, ed_i, edd_i``) with two Gaussian sets per input (eq. 21 and Fig. 1),

    mu_N(u) = exp(-((u + c) / sigma)^2),     mu_P(u) = exp(-((u - c) / sigma)^2),

2^k rules (all N/P combinations; the paper's "9" in eqs. 22, 27-29 is a typo for 8), product
inference (eq. 24), singleton consequents ``ybar_i^l`` and center-average defuzzification (eq. 23):

    z_i^l = prod_j mu_{A_j^l}(u_ij),      f_i = sum_l ybar_i^l z_i^l / sum_l z_i^l.

The normalised strengths ``w_i^l = z_i^l / sum_l z_i^l`` are computed in the log domain (a
softmax of ``log z``): far from every center all ``z`` underflow to 0 and the plain quotient is
0/0. The gradient update of eq. 29 is ``ybar_i^l += alpha * w_i^l * s_i``, where ``s_i`` stands
for ``(Jh^-1 (edd + kd ed + kp e))_i``, the paper's substitute for the unknown estimation error.

Rule ``l`` (0 <= l < 2^k) takes set P for input j when bit ``k - 1 - j`` of l is 1, else N: rule 0
is (N, N, N), rule 2^k - 1 is (P, P, P).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from voltarm.errors import ParameterError

FloatArray = np.ndarray


class AdaptiveFuzzyEstimator:
    """A bank of n adaptive fuzzy systems with k inputs each, vectorised over motors and rules.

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
        centers: Sequence[float],
        widths: Sequence[float],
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
        # bits[l, j] = 1 when rule l uses set P for input j.
        rules = np.arange(self.n_rules)[:, None]
        shifts = np.arange(self.k - 1, -1, -1)[None, :]
        self.rule_bits = ((rules >> shifts) & 1).astype(float)
        self._bits_t = np.ascontiguousarray(self.rule_bits.T)  # (k, rules)
        ybar0 = np.broadcast_to(
            np.asarray(initial_consequents, dtype=float), (self.n, self.n_rules)
        )
        self._ybar0 = ybar0.copy()
        self.ybar = self._ybar0.copy()
        self._inv_sigma = 1.0 / sigma

    def reset(self) -> None:
        """Restore the initial consequents."""
        self.ybar[:] = self._ybar0

    # --- inference ----------------------------------------------------------------------------

    def log_memberships(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(log mu_N(u), log mu_P(u))``, each (n, k)."""
        log_n = -(((u + self.centers) * self._inv_sigma) ** 2)
        log_p = -(((u - self.centers) * self._inv_sigma) ** 2)
        return log_n, log_p

    def log_firing(self, u: FloatArray) -> FloatArray:
        """``log z_i^l`` (eq. 24 in the log domain), (n, 2^k).

        Args:
            u: Inputs, (n, k).
        """
        log_n, log_p = self.log_memberships(u)
        return log_n.sum(axis=1, keepdims=True) + (log_p - log_n) @ self._bits_t

    def firing_strengths(self, u: FloatArray) -> FloatArray:
        """``z_i^l`` (eq. 24), (n, 2^k). May underflow to 0 far from the centers."""
        return np.exp(self.log_firing(u))

    def weights(self, u: FloatArray) -> FloatArray:
        """Normalised strengths ``z / sum z`` from the log domain, (n, 2^k); rows sum to 1."""
        lz = self.log_firing(u)
        lz -= lz.max(axis=1, keepdims=True)
        w = np.exp(lz)
        w /= w.sum(axis=1, keepdims=True)
        return w

    def output(self, w: FloatArray) -> FloatArray:
        """Center-average defuzzification (eq. 23) from normalised strengths, (n,)."""
        return np.einsum("il,il->i", self.ybar, w)

    # --- adaptation ---------------------------------------------------------------------------

    def update(self, w: FloatArray, s: FloatArray) -> None:
        """Gradient step of eq. 29: ``ybar_i^l += alpha * w_i^l * s_i``.

        Args:
            w: Normalised strengths at this tick, (n, 2^k) (from :meth:`weights`).
            s: ``Jh^-1 (edd + kd ed + kp e)``, (n,).
        """
        if self.alpha != 0.0:
            self.ybar += (self.alpha * s)[:, None] * w
