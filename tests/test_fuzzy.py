"""The adaptive fuzzy estimator's compiled inference and update against its definition (paper
eqs. 21, 23, 24, 29), and its sets' checks."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import pytest

from voltarm.control import AdaptiveFuzzyEstimator
from voltarm.control.fuzzy import adapt, centre_average, normalised_weights, rule_table

C = np.array([0.1, 0.5, 5.0])
SIGMA = np.array([0.1, 0.5, 5.0])
BITS_T = np.ascontiguousarray(rule_table(3).T)


def mu(u: float, c: float, sigma: float, positive: bool) -> float:
    return float(np.exp(-((((u - c) if positive else (u + c)) / sigma) ** 2)))


def strengths(u: np.ndarray) -> np.ndarray:
    """``z^l`` of one system by the definition (eq. 24), (8,)."""
    return np.array(
        [np.prod([mu(u[j], C[j], SIGMA[j], bool(bits[j])) for j in range(3)])
         for bits in rule_table(3)]
    )  # fmt: skip


def weights(u: Sequence[float] | np.ndarray) -> np.ndarray:
    """The compiled normalised strengths of one system with inputs u (3,)."""
    out = np.empty(8)
    normalised_weights(np.asarray(u, dtype=float), C, 1.0 / SIGMA, BITS_T, out)
    return out


def test_rule_table_covers_all_combinations() -> None:
    est = AdaptiveFuzzyEstimator(2, C, SIGMA, alpha=0.1)
    assert est.n_rules == 8
    combos = {tuple(row) for row in est.rule_bits.astype(int)}
    assert combos == set(itertools.product((0, 1), repeat=3))
    np.testing.assert_array_equal(est.rule_bits[0], [0, 0, 0])  # NNN
    np.testing.assert_array_equal(est.rule_bits[6], [1, 1, 0])  # PPN


def test_weights_at_the_centers_are_the_normalised_product() -> None:
    for signs in itertools.product((-1.0, 1.0), repeat=3):
        u = np.array(signs) * C  # the point where each input sits on one set's center
        z = strengths(u)
        np.testing.assert_allclose(weights(u), z / z.sum(), rtol=1e-13)
        # the rule whose sets are exactly those centers fires with strength 1, the most
        best = int("".join("1" if s > 0 else "0" for s in signs), 2)
        assert z[best] == pytest.approx(1.0)
        assert int(np.argmax(weights(u))) == best


def test_normalisation_far_from_every_center() -> None:
    for u, rule in (([1e6, -1e6, 1e6], 0b101), ([-1e6, -1e6, -1e6], 0b000),
                    ([1e6, 3e6, -2e6], 0b110)):  # fmt: skip
        assert np.all(strengths(np.array(u)) == 0.0)  # the plain quotient would be 0/0
        w = weights(u)
        assert np.all(np.isfinite(w))
        assert w.sum() == pytest.approx(1.0, abs=1e-15)
        assert w[rule] == pytest.approx(1.0)  # the rule of the sets on u's side takes it all


def test_one_update_equals_eq29_by_hand() -> None:
    rng = np.random.default_rng(1)
    n = 3
    est = AdaptiveFuzzyEstimator(n, C, SIGMA, alpha=0.285, initial_consequents=0.0)
    est.ybar[:] = rng.normal(size=(n, 8))
    before = est.ybar.copy()
    u = rng.normal(size=(n, 3)) * C
    s = rng.normal(size=n)
    w = np.array([weights(u[i]) for i in range(n)])
    f = np.array([centre_average(est.ybar[i], w[i]) for i in range(n)])
    adapt(est.ybar, w, s, np.zeros(n), 0.285, np.full(n, 40.0), False)
    for i in range(n):
        z = strengths(u[i])
        np.testing.assert_allclose(f[i], np.sum(before[i] * z) / np.sum(z), rtol=1e-12)  # eq. 23
        expected = before[i] + 0.285 * z / np.sum(z) * s[i]  # eq. 29
        np.testing.assert_allclose(est.ybar[i], expected, rtol=1e-12, atol=1e-15)
    est.reset()
    assert np.all(est.ybar == 0.0)


def test_alpha_zero_freezes_consequents() -> None:
    ybar = np.full((2, 8), 1.5)
    w = np.array([weights(np.zeros(3))] * 2)
    adapt(ybar, w, np.array([10.0, -10.0]), np.zeros(2), 0.0, np.full(2, 40.0), False)
    assert np.all(ybar == 1.5)
    np.testing.assert_allclose([centre_average(ybar[i], w[i]) for i in range(2)], 1.5)


def test_anti_windup_stops_adapting_into_saturation_and_keeps_the_consequents_inside() -> None:
    v_limit = np.array([10.0, 10.0, 10.0])
    ybar = np.array([[9.9] * 8, [0.0] * 8, [0.0] * 8])
    w = np.array([weights(np.zeros(3))] * 3)
    s = np.array([1.0, 1.0, -1.0])
    v = np.array([0.0, 10.0, 10.0])  # motor 1 saturated and driven further; motor 2 not further
    adapt(ybar, w, s, v, 1.0, v_limit, True)
    assert np.all(ybar[0] == 10.0)  # the projection: the step would have left the limit
    assert np.all(ybar[1] == 0.0)  # conditional integration: no step into saturation
    np.testing.assert_allclose(ybar[2], -w[2])  # back from the limit: adapts


@pytest.mark.parametrize("bad", [dict(centers=[0.1, 0.0, 1.0]), dict(widths=[1.0, -1.0, 1.0])])
def test_invalid_sets(bad: dict) -> None:
    kwargs = dict(centers=C, widths=SIGMA) | bad
    with pytest.raises(ValueError, match="positive"):
        AdaptiveFuzzyEstimator(1, alpha=0.1, **kwargs)


def _scalar_run(alpha: float, offset: float = 3.0, seconds: float = 20.0) -> tuple[float, float]:
    """A double integrator xdd = u - d with an unknown constant offset d, under the law
    u = a_d + kd ed + kp e + f and the update of eq. 29 with s = edd + kd ed + kp e: the
    closed loop is edd + kd ed + kp e = d - f (eq. 19), so s is the estimation error."""
    T, kp, kd = 1e-3, 388.0, 108.0
    ybar = np.zeros((1, 8))
    limit = np.full(1, np.inf)
    x, v, v_prev = 0.02, 0.0, 0.0
    steps = round(seconds / T)
    e = 0.0
    w = np.empty((1, 8))
    for k in range(steps):
        t = k * T
        xd, vd, ad = 0.05 * np.sin(t), 0.05 * np.cos(t), -0.05 * np.sin(t)
        a_meas = 0.0 if k == 0 else (v - v_prev) / T
        e, ed, edd = xd - x, vd - v, ad - a_meas
        w[0] = weights(np.array([e, ed, edd]))
        u = ad + kd * ed + kp * e + centre_average(ybar[0], w[0])
        adapt(ybar, w, np.array([edd + kd * ed + kp * e]), np.zeros(1), alpha, limit, False)
        v_prev = v
        acc = u - offset  # exact zero-order-hold step of the double integrator
        x, v = x + T * v + 0.5 * T**2 * acc, v + T * acc
    return abs(e), centre_average(ybar[0], weights(np.array([e, 0.0, 0.0])))


def test_estimator_removes_a_constant_unknown_offset() -> None:
    err_adapt, f_final = _scalar_run(alpha=0.285)
    err_frozen, _ = _scalar_run(alpha=0.0)
    assert err_frozen == pytest.approx(3.0 / 388.0, rel=0.05)  # PD alone: e = d / kp
    assert err_adapt < 1e-4 * err_frozen
    assert f_final == pytest.approx(3.0, rel=1e-3)  # f has learned the offset
