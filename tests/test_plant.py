"""The electric arm against independent truth: closed form, power balance, RK4 convergence."""

from __future__ import annotations

import numpy as np
import pytest

import scara_closed_form as cf
from voltarm import ElectricArm, MotorBank, Robot

# docs/scara.md motor table, written out here rather than read from the code under test.
R, L, KB, KM, J, B, GEAR = 1.6, 4.8e-3, 0.26, 0.26, 2e-4, 1e-3, 0.01


def closed_form_derivative(x: np.ndarray, v: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """docs/model.md first form: (J/r + r D) qdd = Km I - (B/r + r C) qd - r G."""
    q, qd, i = x[:3], x[3:6], x[6:]
    lhs = J / GEAR * np.eye(3) + GEAR * cf.mass_matrix(q)
    rhs = KM * i - B / GEAR * qd - GEAR * cf.coriolis(q, qd) - GEAR * cf.gravity(q)
    qdd = np.linalg.solve(lhs, rhs)
    didt = (v - phi - R * i - KB / GEAR * qd) / L
    return np.concatenate([qd, qdd, didt])


@pytest.mark.parametrize("backend", ["compiled", "pinocchio"])
def test_derivative_matches_closed_form(
    scara: Robot, scara_motors: MotorBank, rng: np.random.Generator, backend: str
) -> None:
    scara_arm = ElectricArm(scara, scara_motors, backend=backend)
    for _ in range(200):
        q, qd = cf.random_state(rng)
        x = np.concatenate([q, qd, rng.uniform(-20, 20, 3)])
        v = rng.uniform(-40, 40, 3)
        phi = rng.uniform(-2, 2, 3)
        expected = closed_form_derivative(x, v, phi)
        np.testing.assert_allclose(scara_arm.derivative(x, v, phi), expected, rtol=1e-10, atol=1e-9)


def _voltage(t: float) -> np.ndarray:
    return np.array([12 * np.sin(3 * t), -8 * np.cos(2 * t) + 4, 10 * np.sin(5 * t + 0.3)])


def _phi(t: float) -> np.ndarray:
    return np.array([0.5 * np.sin(7 * t), 0.0, -0.3])


@pytest.mark.slow
def test_power_balance_open_loop(scara_arm: ElectricArm) -> None:
    """v I = R I^2 + d/dt(L I^2/2) + d/dt(T + V) + B qd^2/r^2 + phi I, integrated over 2 s.

    The test integrates the state with continuously varying voltages and, alongside it, the
    energy flows, with its own RK4 on the augmented system.
    """
    arm = scara_arm

    def aug(t: float, y: np.ndarray) -> np.ndarray:
        x = y[:9]
        v, phi = _voltage(t), _phi(t)
        p = arm.power(x, v, phi)
        return np.concatenate(
            [
                arm.derivative(x, v, phi),
                [p["input"], p["resistive"] + p["damping"] + p["disturbance"]],
            ]
        )

    x0 = arm.initial_state(np.array([0.2, 0.8, 0.15]))
    y = np.concatenate([x0, [0.0, 0.0]])
    h, steps = 1e-4, 20_000  # 2 s
    input_abs = 0.0
    for k in range(steps):
        t = k * h
        k1 = aug(t, y)
        k2 = aug(t + h / 2, y + h / 2 * k1)
        k3 = aug(t + h / 2, y + h / 2 * k2)
        k4 = aug(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        input_abs += h * abs(k1[9])
    e_in, e_out = y[9], y[10]
    stored = arm.stored_energy(y[:9]) - arm.stored_energy(x0)
    residual = e_in - e_out - stored
    assert input_abs > 1.0  # the run really moved energy [J]
    assert abs(residual) < 1e-6 * input_abs, (residual, input_abs)


def _run(arm: ElectricArm, substeps: int, T: float = 0.01, duration: float = 1.0) -> np.ndarray:
    x = arm.initial_state(np.array([0.2, 0.8, 0.15]))
    ticks = round(duration / T)
    for k in range(ticks):
        t = k * T
        x = arm.integrate(x, _voltage(t), _phi(t), T, substeps=substeps)
    return x


def test_rk4_fourth_order_convergence(scara_arm: ElectricArm) -> None:
    """Halving the step divides the error of a 1 s run by about 2^4 = 16."""
    ref = _run(scara_arm, 256)  # h = 39 us
    # h = 625, 312, 156 us: well inside the asymptotic range (L / R = 3 ms)
    errors = [np.linalg.norm((_run(scara_arm, s) - ref)[:6]) for s in (16, 32, 64)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    for ratio in ratios:
        assert 15.0 < ratio < 17.5, (errors, ratios)


def test_step_saturates_commanded_voltage(scara_arm: ElectricArm) -> None:
    x0 = scara_arm.initial_state(np.array([0.1, 0.5, 0.1]))
    phi = np.zeros(3)
    a = scara_arm.integrate(x0, np.array([100.0, -300.0, 40.0]), phi, 1e-3)
    b = scara_arm.integrate(x0, np.array([40.0, -40.0, 40.0]), phi, 1e-3)
    c = scara_arm.integrate(x0, np.array([39.0, -40.0, 40.0]), phi, 1e-3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(b, c)
    np.testing.assert_array_equal(
        scara_arm.amplifier(np.array([100.0, -300.0, 3.0])), [40.0, -40.0, 3.0]
    )


def test_prismatic_steady_state(scara_arm: ElectricArm) -> None:
    """The quill (decoupled from joints 1-2, D33 = m3, C3 = 0) settles at the speed where the
    motor's torque balances damping and gravity: with I = (v - Kb qd / r) / R,
    Km I / r = B qd / r^2 - m3 g  (closed form of the DC motor at steady state)."""
    x = scara_arm.initial_state(np.array([0.3, 0.6, 0.2]))
    v = np.array([0.0, 0.0, 5.0])
    for _ in range(2000):  # 2 s; mechanical time constant (J + r^2 m3) R / Km^2 ~ 5 ms
        x = scara_arm.integrate(x, v, np.zeros(3), 1e-3, substeps=4)
    expected_qd3 = (KM * 5.0 / (GEAR * R) + cf.M3 * cf.GRAV) / (
        KM * KB / (GEAR**2 * R) + B / GEAR**2
    )
    assert x[5] == pytest.approx(expected_qd3, rel=1e-9)
    assert x[8] == pytest.approx((5.0 - KB * expected_qd3 / GEAR) / R, rel=1e-9)
    np.testing.assert_allclose(x[[0, 1, 3, 4, 6, 7]], [0.3, 0.6, 0, 0, 0, 0], atol=1e-12)


def test_motor_bank_from_keywords(scara_motors: MotorBank) -> None:
    bank = MotorBank.create(n=3, R=R, L=[L, L, L], Kb=KB, Km=KM, J=J, B=B, r=GEAR, v_max=40.0)
    np.testing.assert_array_equal(bank.L, scara_motors.L)
    np.testing.assert_allclose(bank.reflected_inertia, J / GEAR**2)
    with pytest.raises(ValueError):
        bank.R[0] = 2.0  # read-only
