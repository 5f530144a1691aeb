"""The adaptive fuzzy estimator against its definition (paper eqs. 23, 24, 29)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from voltarm.control import AdaptiveFuzzyEstimator

C = np.array([0.1, 0.5, 5.0])
SIGMA = np.array([0.1, 0.5, 5.0])


def mu(u: float, c: float, sigma: float, positive: bool) -> float:
    return float(np.exp(-((((u - c) if positive else (u + c)) / sigma) ** 2)))


def test_rule_table_covers_all_combinations() -> None:
    est = AdaptiveFuzzyEstimator(2, C, SIGMA, alpha=0.1)
    assert est.n_rules == 8
    combos = {tuple(row) for row in est.rule_bits.astype(int)}
    assert combos == set(itertools.product((0, 1), repeat=3))
    np.testing.assert_array_equal(est.rule_bits[0], [0, 0, 0])  # NNN
    np.testing.assert_array_equal(est.rule_bits[6], [1, 1, 0])  # PPN


def test_firing_strengths_at_the_centers_equal_the_product() -> None:
    est = AdaptiveFuzzyEstimator(1, C, SIGMA, alpha=0.0)
    for signs in itertools.product((-1.0, 1.0), repeat=3):
        u = np.array([signs]) * C  # the point where each input sits on one set's center
        z = est.firing_strengths(u)[0]
        for rule, bits in enumerate(est.rule_bits):
            expected = np.prod([mu(u[0, j], C[j], SIGMA[j], bool(bits[j])) for j in range(3)])
            assert z[rule] == pytest.approx(expected, rel=1e-13)
        # the rule whose sets are exactly those centers fires with strength 1
        best = int("".join("1" if s > 0 else "0" for s in signs), 2)
        assert z[best] == pytest.approx(1.0)


def test_normalisation_far_from_every_center() -> None:
    est = AdaptiveFuzzyEstimator(3, C, SIGMA, alpha=0.0)
    u = np.array([[1e6, -1e6, 1e6], [-1e6, -1e6, -1e6], [1e6, 3e6, -2e6]])
    assert np.all(est.firing_strengths(u) == 0.0)  # the plain quotient would be 0/0
    w = est.weights(u)
    assert np.all(np.isfinite(w))
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    # Far on the positive side of every input, the all-P rule takes all the weight.
    assert w[0, 0b101] == pytest.approx(1.0)
    assert w[1, 0b000] == pytest.approx(1.0)


def test_one_update_equals_eq29_by_hand() -> None:
    rng = np.random.default_rng(1)
    n = 3
    est = AdaptiveFuzzyEstimator(n, C, SIGMA, alpha=0.285, initial_consequents=0.0)
    est.ybar[:] = rng.normal(size=(n, 8))
    before = est.ybar.copy()
    u = rng.normal(size=(n, 3)) * C
    s = rng.normal(size=n)
    w = est.weights(u)
    f = est.output(w)
    est.update(w, s)
    for i in range(n):
        z = np.array(
            [
                np.prod([mu(u[i, j], C[j], SIGMA[j], bool(bits[j])) for j in range(3)])
                for bits in est.rule_bits
            ]
        )
        np.testing.assert_allclose(f[i], np.sum(before[i] * z) / np.sum(z), rtol=1e-12)
        expected = before[i] + 0.285 * z / np.sum(z) * s[i]  # eq. 29
        np.testing.assert_allclose(est.ybar[i], expected, rtol=1e-12, atol=1e-15)
    est.reset()
    assert np.all(est.ybar == 0.0)


def test_alpha_zero_freezes_consequents() -> None:
    est = AdaptiveFuzzyEstimator(2, C, SIGMA, alpha=0.0, initial_consequents=1.5)
    w = est.weights(np.zeros((2, 3)))
    est.update(w, np.array([10.0, -10.0]))
    assert np.all(est.ybar == 1.5)
    np.testing.assert_allclose(est.output(w), 1.5)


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
    est = AdaptiveFuzzyEstimator(1, [0.1, 0.5, 5.0], [0.1, 0.5, 5.0], alpha=alpha)
    x, v, v_prev = 0.02, 0.0, 0.0
    steps = round(seconds / T)
    e = 0.0
    for k in range(steps):
        t = k * T
        xd, vd, ad = 0.05 * np.sin(t), 0.05 * np.cos(t), -0.05 * np.sin(t)
        a_meas = 0.0 if k == 0 else (v - v_prev) / T
        e, ed, edd = xd - x, vd - v, ad - a_meas
        w = est.weights(np.array([[e, ed, edd]]))
        u = ad + kd * ed + kp * e + est.output(w)[0]
        est.update(w, np.array([edd + kd * ed + kp * e]))
        v_prev = v
        acc = u - offset  # exact zero-order-hold step of the double integrator
        x, v = x + T * v + 0.5 * T**2 * acc, v + T * acc
    return abs(e), float(est.output(est.weights(np.array([[e, 0.0, 0.0]])))[0])


def test_estimator_removes_a_constant_unknown_offset() -> None:
    err_adapt, f_final = _scalar_run(alpha=0.285)
    err_frozen, _ = _scalar_run(alpha=0.0)
    assert err_frozen == pytest.approx(3.0 / 388.0, rel=0.05)  # PD alone: e = d / kp
    assert err_adapt < 1e-4 * err_frozen
    assert f_final == pytest.approx(3.0, rel=1e-3)  # f has learned the offset
