"""Disturbance voltages against their definitions."""

from __future__ import annotations

import numpy as np
import pytest

from voltarm.disturbances import Noise, PulseTrain, Sine, Step, total

EPS = 1e-9


def test_pulse_train_edges() -> None:
    """Simulation 2: period 2 s, 2 V, delay 0.7 s, width 30 % of the period (0.6 s)."""
    pulse = PulseTrain(3, period=2.0, amplitude=2.0, delay=0.7, width=0.3)
    cases = {
        0.0: 0.0,
        0.7 - EPS: 0.0,  # before the delay
        0.7: 2.0,  # rising edge at the delay
        0.7 + 0.6 - EPS: 2.0,  # still on just before the width
        0.7 + 0.6 + EPS: 0.0,  # off after the width
        2.7 - EPS: 0.0,
        2.7 + EPS: 2.0,  # next period
        4.7 + 0.3: 2.0,
        10.7 + 0.6 + EPS: 0.0,
    }
    t = np.array(list(cases))
    phi = pulse.sample(t)
    assert phi.shape == (len(t), 3)
    for i, expected in enumerate(cases.values()):
        np.testing.assert_array_equal(phi[i], [expected] * 3, err_msg=f"t = {t[i]}")


def test_pulse_train_duty_cycle_on_the_tick_grid() -> None:
    t = np.arange(0, 12000) * 1e-3
    on = PulseTrain(1, 2.0, 2.0, 0.7, 0.3).sample(t)[:, 0] > 0
    assert on.sum() == pytest.approx(6 * 600, abs=6)  # six pulses of 600 ticks in 12 s
    assert not on[t < 0.7].any()


def test_selected_motors_and_amplitudes() -> None:
    step = Step(3, amplitude=[1.0, -2.0], time=0.5, motors=[0, 2])
    phi = step.sample(np.array([0.4, 0.5, 1.0]))
    np.testing.assert_array_equal(phi, [[0, 0, 0], [1, 0, -2], [1, 0, -2]])
    with pytest.raises(ValueError, match="indices"):
        Step(3, 1.0, motors=[3])


def test_sine_and_sum() -> None:
    t = np.linspace(0, 1, 11)
    sine = Sine(2, amplitude=0.5, frequency=2.0, phase=0.1)
    np.testing.assert_allclose(sine.sample(t)[:, 1], 0.5 * np.sin(4 * np.pi * t + 0.1))
    both = total([sine, Step(2, 1.0)], t, 2)
    np.testing.assert_allclose(both, sine.sample(t) + 1.0)


def test_noise_is_seeded() -> None:
    t = np.arange(1000) * 1e-3
    a = Noise(3, 0.2, seed=5).sample(t)
    b = Noise(3, 0.2, seed=5).sample(t)
    c = Noise(3, 0.2, seed=6).sample(t)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.std() == pytest.approx(0.2, rel=0.1)
