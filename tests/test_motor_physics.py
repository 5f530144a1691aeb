"""Heating and drive limits against independent truth: the thermal ODE's closed form and an
independent integration, the energy and heat balances, the derivative written out by hand."""

from __future__ import annotations

import dataclasses
import re
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from conftest import CONFIGS
from power_balance import energy_balance, rk4_step
from voltarm import ElectricArm, MotorBank, Robot
from voltarm.actuators.cogging import Cogging
from voltarm.actuators.limits import DriveLimits
from voltarm.actuators.thermal import Thermal
from voltarm.config import load_config
from voltarm.errors import MotorParameterError, OverheatingError
from voltarm.experiment import Experiment
from voltarm.sim import simulate

# docs/scara.md motor table, written out here rather than read from the code under test.
R, L, KB, KM, GEAR = 1.6, 4.8e-3, 0.26, 0.26, 0.01


def _locked(scara_motors: MotorBank, **thermal: Any) -> MotorBank:
    """The SCARA's motors with a rotor so heavy (1e6 kg m^2, 1e10 at the joint) that the joints
    do not move in a minute: no back-EMF, the current settles at V / R(T)."""
    heavy = MotorBank.create(joint_names=scara_motors.joint_names, R=R, L=L, Kb=KB, Km=KM,
                             J=1e6, B=1e-3, r=GEAR, v_max=40.0)  # fmt: skip
    return dataclasses.replace(heavy, thermal=Thermal.create(heavy.joint_names, **thermal))


@pytest.mark.parametrize("backend", ["compiled", "pinocchio"])
def test_winding_temperature_follows_the_first_order_closed_form(
    scara: Robot, scara_motors: MotorBank, backend: str
) -> None:
    """Tempcoef 0, the rotor locked: I(t) = V / R (1 - exp(-t / te)), te = L / R, and
    C dT/dt = R I^2 - (T - Ta) / Rth solves in closed form; for t >> te, T(t) = Ta +
    R I^2 Rth (1 - exp(-t / tau)), less 1.5 te R I^2 / C exp(-t / tau) of the current's rise."""
    rth, tau, ambient = 0.5, 10.0, 30.0
    arm = ElectricArm(scara, _locked(scara_motors, resistance=rth, timeconst=tau, tempcoef=0.0,
                                     ambient=ambient), backend=backend)  # fmt: skip
    v = np.array([10.0, 4.0, -6.0])
    x = arm.initial_state(np.array([0.2, 0.8, 0.15]))
    assert x.shape == (12,) and x[9:].tolist() == [ambient] * 3
    power = v**2 / R
    te, C = L / R, tau / rth
    T, worst = 0.01, 0.0
    for k in range(1, 3001):  # 30 s
        x = arm.integrate(x, v, np.zeros(3), T, substeps=8)
        t = k * T
        decay = np.exp(-t / tau)
        rise = (
            tau * (1 - decay)
            - 2 * (np.exp(-t / te) - decay) / (1 / tau - 1 / te)
            + (np.exp(-2 * t / te) - decay) / (1 / tau - 2 / te)
        )
        worst = max(worst, float(np.max(np.abs(x[9:] - ambient - power / C * rise))))
        if t > 0.1:  # the current's rise is over: the first-order closed form less its deficit
            late = ambient + power * rth * (1 - decay) - 1.5 * te * power / C * decay
            np.testing.assert_allclose(x[9:], late, atol=5e-5)
    assert np.max(np.abs(x[3:6])) < 1e-6  # locked
    np.testing.assert_allclose(x[6:9], v / R, rtol=1e-5)  # the back-EMF of a creeping rotor
    assert x[9] - ambient > 0.95 * power[0] * rth  # heated by 3 time constants: 30 K of 31.25
    assert worst < 1e-4, worst  # [K], of a 30 K rise


@pytest.mark.parametrize("backend", ["compiled", "pinocchio"])
def test_winding_and_housing_follow_the_two_node_closed_form(
    scara: Robot, scara_motors: MotorBank, backend: str
) -> None:
    """Two nodes, tempcoef 0, the rotor locked: after the current's rise (ms) the power
    P = V^2 / R is constant and ``d[T, Th]/dt = A [T, Th] + b`` is linear, solved here by
    scipy's matrix exponential; the steady rise is P (R1 + R2), as one node of R1 + R2.
    Measured: within 4.6e-4 K over 60 s of a rise heading for 180 K."""
    r1, tau_w, r2, tau_h, ambient = 2.0, 3.0, 6.0, 40.0, 20.0
    cw, ch = tau_w / r1, tau_h / r2
    thermal = Thermal.create(scara.joint_names, resistance=r1, timeconst=tau_w,
                             housing_resistance=r2, housing_timeconst=tau_h, tempcoef=0.0,
                             ambient=ambient)  # fmt: skip
    heavy = _locked(scara_motors, resistance=1.0, timeconst=1.0)
    arm = ElectricArm(scara, dataclasses.replace(heavy, thermal=thermal), backend=backend)
    assert arm.state_blocks == ("q", "qd", "I", "T", "Th")
    v = np.array([6.0, 3.0, -4.0])
    x = arm.initial_state(np.array([0.2, 0.8, 0.15]))
    assert x[9:].tolist() == [ambient] * 6
    x = arm.integrate(x, v, np.zeros(3), 0.05, substeps=40)  # the current has risen (te 3 ms)
    power = v**2 / R
    A = np.array([[-1 / (r1 * cw), 1 / (r1 * cw)], [1 / (r1 * ch), -1 / (r1 * ch) - 1 / (r2 * ch)]])
    start = x[9:].copy()
    worst = 0.0
    for k in range(1, 601 if backend == "compiled" else 201):  # 60 s (20 s in numpy)
        x = arm.integrate(x, v, np.zeros(3), 0.1, substeps=40)  # h 2.5 ms, te 3 ms
        for j in range(3):
            b = np.array([power[j] / cw, ambient / (r2 * ch)])
            steady = np.linalg.solve(A, -b)
            y0 = np.array([start[j], start[3 + j]])
            y = steady + expm(A * (k * 0.1)) @ (y0 - steady)
            worst = max(worst, abs(x[9 + j] - y[0]), abs(x[12 + j] - y[1]))
    # [K]: the locked rotor creeps (2.5e-6 rad/s), its back-EMF lowering the current by 2.5e-6
    assert worst < 5e-6 * float(np.max(power)) * (r1 + r2), worst  # and the power by 5e-6
    # the steady state of the closed form, P (R1 + R2) above ambient and P R2 for the housing,
    # is a rest of the code's derivative
    steady, heat = x.copy(), R * x[6:9] ** 2  # at the state's own current
    steady[9:12], steady[12:] = ambient + heat * (r1 + r2), ambient + heat * r2
    rates = arm.derivative(steady, v, np.zeros(3))[9:]
    assert np.max(np.abs(rates)) < 1e-9 * float(np.max(power)) / min(cw, ch), rates  # [K/s]
    assert x[9] - ambient > 0.3 * power[0] * (r1 + r2) and x[12] < x[9]  # the housing lags


def test_a_catalogue_motor_s_two_nodes_are_its_datasheet_s() -> None:
    sets = ["motors={motor: brushed_26mm_12v, r: 0.01, thermal: {nodes: 2}}", "duration=0.2"]
    exp = _heating_run(*sets)
    th = exp.motors.thermal
    assert th is not None and th.two_node and th.housing_resistance is not None
    np.testing.assert_allclose(th.resistance, 4.5)  # [K/W] winding-housing (the datasheet's)
    np.testing.assert_allclose(th.resistance * th.capacitance, 8.9)  # [s] the winding's
    np.testing.assert_allclose(th.housing_resistance, 16.0)  # [K/W] housing-ambient
    assert th.housing_capacitance is not None
    np.testing.assert_allclose(th.housing_resistance * th.housing_capacitance, 790.0)  # [s]
    res = exp.run()
    assert res["housing_temperature"].shape == res["temperature"].shape
    # a housing given beside a catalogue motor makes two nodes: the winding's the datasheet's
    mixed = _heating_run(
        "motors={motor: brushed_26mm_12v, r: 0.01, thermal: "
        "{housing_resistance: 10.0, housing_timeconst: 500.0}}"
    ).motors.thermal
    assert mixed is not None and mixed.housing_resistance is not None
    np.testing.assert_allclose(mixed.resistance, 4.5)
    np.testing.assert_allclose(mixed.resistance * mixed.capacitance, 8.9)
    np.testing.assert_allclose(mixed.housing_resistance, 10.0)
    with pytest.raises(MotorParameterError, match=r"thermal.nodes.*catalogue motors"):
        _heating_run("motors={R: 1.6, thermal: {nodes: 2}}")


def test_hot_resistance_against_an_independent_integration(
    scara: Robot, scara_motors: MotorBank
) -> None:
    """With tempcoef, I falls as the winding heats: scipy's integration of the locked motor,
    L dI/dt = V - R(T) I, C dT/dt = R(T) I^2 - (T - Ta) / Rth, R(T) = R (1 + a (T - T0))."""
    rth, C, a, T0, Ta = 0.5, 2.0, 0.0039, 20.0, 25.0
    arm = ElectricArm(scara, _locked(scara_motors, resistance=rth, capacitance=C, tempcoef=a,
                                     reftemp=T0, ambient=Ta))  # fmt: skip
    v = np.array([12.0, 8.0, 5.0])

    def rate(_t: float, y: np.ndarray) -> np.ndarray:
        i, temp = y[:3], y[3:]
        hot = R * (1 + a * (temp - T0))
        return np.concatenate([(v - hot * i) / L, (hot * i**2 - (temp - Ta) / rth) / C])

    times = np.arange(1, 501) * 0.01  # 5 s, 5 time constants
    y0 = np.concatenate([np.zeros(3), np.full(3, Ta)])
    ref = solve_ivp(rate, (0, 5.0), y0, t_eval=times, method="LSODA", rtol=1e-12, atol=1e-12).y.T
    x = arm.initial_state(np.array([0.2, 0.8, 0.15]))
    out = []
    for _ in times:
        x = arm.integrate(x, v, np.zeros(3), 0.01, substeps=8)
        out.append(x[6:].copy())
    np.testing.assert_allclose(np.array(out)[:, 3:], ref[:, 3:], atol=2e-4)  # [K]
    np.testing.assert_allclose(np.array(out)[:, :3], ref[:, :3], rtol=1e-4)  # [A]
    hot = R * (1 + a * (x[9:] - T0))
    np.testing.assert_allclose(x[6:9], v / hot, rtol=1e-5)  # the current of the hot winding
    assert x[9] - Ta > 30.0


def _derivative_by_hand(x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """dI/dt and dT/dt of docs/model.md written out (the limits of ``arm`` as numbers)."""
    i, temp = x[6:9], x[9:]
    a, T0, Ta, rth, C = 0.004, 25.0, 20.0, 2.0, 3.0
    hot = R * (1 + a * (temp - T0))
    didt = (v - hot * i - KB / GEAR * x[3:6]) / L
    didt = np.clip(didt, -400.0, 400.0)
    didt[(i >= 5.0) & (didt > 0)] = 0.0
    didt[(i <= -5.0) & (didt < 0)] = 0.0
    dtdt = (hot * i**2 - (temp - Ta) / rth) / C
    return np.concatenate([didt, dtdt])


@pytest.mark.parametrize("backend", ["compiled", "pinocchio"])
def test_the_derivative_with_heating_and_limits_is_the_documented_one(
    scara: Robot, scara_motors: MotorBank, rng: np.random.Generator, backend: str
) -> None:
    th = Thermal.create(scara.joint_names, resistance=2.0, capacitance=3.0, tempcoef=0.004,
                        reftemp=25.0, ambient=20.0)  # fmt: skip
    lim = DriveLimits.create(scara.joint_names, torque=0.9, current=5.0, current_rate=400.0)
    both = dataclasses.replace(scara_motors, thermal=th, limits=lim)
    free = dataclasses.replace(scara_motors, thermal=th)
    arm = ElectricArm(scara, both, backend=backend)
    plain = ElectricArm(scara, free, backend=backend)
    clipped = 0
    for _ in range(200):
        x = np.concatenate([rng.uniform(-1, 1, 3) + np.array([0, 1, 0.2]), rng.normal(size=3),
                            rng.uniform(-7, 7, 3), rng.uniform(0, 150, 3)])  # fmt: skip
        v = rng.uniform(-40, 40, 3)
        d = arm.derivative(x, v, np.zeros(3))
        np.testing.assert_allclose(d[6:], _derivative_by_hand(x, v), rtol=1e-12, atol=1e-9)
        # the torque limit: the joints see clip(Km I, +-0.9 N m) / r, as a current of that
        i_eq = np.clip(KM * x[6:9], -0.9, 0.9) / KM
        same = plain.derivative(np.concatenate([x[:6], i_eq, x[9:]]), v, np.zeros(3))
        np.testing.assert_allclose(d[3:6], same[3:6], rtol=1e-10, atol=1e-9)
        clipped += int(np.any(np.abs(KM * x[6:9]) > 0.9))
    assert clipped > 100


@pytest.mark.slow
def test_heat_balance_with_a_hot_limited_drive(scara: Robot, scara_motors: MotorBank) -> None:
    """The copper loss R(T) I^2 = C dT/dt + (T - Ta) / Rth, integrated over 2 s alongside the
    state with an RK4 of the test's own, the drive holding its current limit."""
    th = Thermal.create(scara.joint_names, resistance=1.0, capacitance=0.5, ambient=25.0)
    lim = DriveLimits.create(scara.joint_names, current=4.0, current_rate=2000.0)
    arm = ElectricArm(scara, dataclasses.replace(scara_motors, thermal=th, limits=lim))
    zero = np.zeros(3)

    def aug(t: float, y: np.ndarray) -> np.ndarray:
        x = y[:12]
        v = np.array([30 * np.sin(3 * t), -25 * np.cos(2 * t) + 4, 20 * np.sin(5 * t + 0.3)])
        p = arm.power(x, v, zero)
        loss = float(np.sum((x[9:] - 25.0) / 1.0))
        return np.concatenate([arm.derivative(x, v, zero), [p["resistive"], loss]])

    x0 = arm.initial_state(np.array([0.2, 0.8, 0.15]))
    y = np.concatenate([x0, np.zeros(2)])
    h, held = 1e-4, 0
    for k in range(20_000):
        y = rk4_step(aug, k * h, y, h)
        held += int(np.any(np.abs(y[6:9]) >= 4.0 - 1e-3))
    copper, to_ambient = y[12:]
    heat = float(np.sum(0.5 * (y[9:12] - 25.0)))  # C (T - Ta)
    assert held > 100  # the drive held a current at its limit for 10 ms and more
    assert np.max(np.abs(y[6:9])) <= 4.0 + 1e-6
    assert copper > 5.0
    assert abs(copper - heat - to_ambient) < 1e-8 * copper


def test_energy_balance_with_hot_windings(scara: Robot, scara_motors: MotorBank) -> None:
    """Without the limits (which set the terminal voltage themselves): v I = R(T) I^2 + damping
    + d/dt(kinetic + potential + magnetic), over 1 s of varying voltages."""
    th = Thermal.create(scara.joint_names, resistance=20.0, capacitance=0.05, ambient=25.0)
    arm = ElectricArm(scara, dataclasses.replace(scara_motors, thermal=th))

    def volts(t: float) -> np.ndarray:
        return np.array([30 * np.sin(3 * t), -25 * np.cos(2 * t) + 4, 20 * np.sin(5 * t + 0.3)])

    run = energy_balance(arm, arm.initial_state(np.array([0.2, 0.8, 0.15])), volts, 1.0)
    assert run.final[9:12].max() - 25.0 > 20.0  # hot: R up by more than 8 %
    assert run.error < 1e-6, run


COG: dict[str, Any] = {
    "amplitude": [0.05, 0.02, 0.03],
    "poles": [6.0, 4.0, 9.0],
    "phase": [0.3, 0.0, 1.0],
}


@pytest.mark.parametrize("backend", ["compiled", "pinocchio"])
def test_cogging_torque_is_the_documented_one(
    scara: Robot, scara_motors: MotorBank, rng: np.random.Generator, backend: str
) -> None:
    """The joints see A / r sin(Np q / r + phase) more (written out)."""
    A, Np, ph = (np.array(COG[k]) for k in ("amplitude", "poles", "phase"))
    cog = Cogging.create(scara.joint_names, **COG)
    arm = ElectricArm(scara, dataclasses.replace(scara_motors, cogging=cog), backend=backend)
    plain = ElectricArm(scara, scara_motors, backend=backend)
    zero = np.zeros(3)
    for _ in range(50):
        x = np.concatenate([rng.uniform(-1, 1, 3) + np.array([0, 1, 0.2]),
                            rng.normal(size=3), rng.uniform(-7, 7, 3)])  # fmt: skip
        v = rng.uniform(-40, 40, 3)
        extra = A / GEAR * np.sin(Np * x[:3] / GEAR + ph)
        # the cogging torque is the same as a current adding extra r / Km
        same = plain.derivative(np.concatenate([x[:6], x[6:] + extra * GEAR / KM]), v, zero)
        np.testing.assert_allclose(arm.derivative(x, v, zero)[3:6], same[3:6], rtol=1e-9,
                                   atol=1e-8)  # fmt: skip


@pytest.mark.slow
def test_cogging_is_conservative(scara: Robot, scara_motors: MotorBank) -> None:
    """v I = R I^2 + damping + d/dt(stored), the cogging's potential A / Np cos(Np q / r +
    phase) included, over 1 s."""
    cog = Cogging.create(scara.joint_names, **COG)
    arm = ElectricArm(scara, dataclasses.replace(scara_motors, cogging=cog))

    def volts(t: float) -> np.ndarray:
        return np.array([12 * np.sin(3 * t), -8 * np.cos(2 * t) + 4, 10 * np.sin(5 * t + 0.3)])

    run = energy_balance(arm, arm.initial_state(np.array([0.2, 0.8, 0.15])), volts, 1.0)
    cogging_swing = float(np.sum(2 * np.array(COG["amplitude"]) / np.array(COG["poles"])))
    assert abs(run.supplied) > 10 * cogging_swing  # [J]
    assert run.error < 1e-6, run


def _heating_run(*overrides: str) -> Experiment:
    return Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=1.0", *overrides]))


def test_the_record_and_summary_have_the_windings_and_the_limits() -> None:
    heat = "motors.thermal={resistance: 8.0, timeconst: 2.0}"
    exp = _heating_run(heat, "motors.saturation={current: 3.0, torque: 0.7, current_rate: 2e4}")
    res = exp.run()
    assert res.completed and res["temperature"].shape == (1000, 3)
    assert res["temperature"][0].tolist() == [25.0] * 3
    from voltarm.analysis.metrics import summary

    out = summary(res)
    assert out["winding_temperature_max_c"] == pytest.approx(float(res["temperature"].max()))
    assert out["winding_temperature_max_c"] > 25.5
    assert 0.0 < out["current_limit_fraction"] < 0.5
    at = np.any(np.abs(res["I"]) >= 3.0 * (1 - 1e-6), axis=1)
    assert out["current_limit_fraction"] == pytest.approx(float(np.mean(at)))
    assert np.max(np.abs(res["I"])) <= 3.0  # the drive held the current
    assert "torque_limit_fraction" in out and "current_rate_limit_fraction" in out
    # the compiled loop and the Python loop give the same record with both features on
    cfg = exp.loaded.config
    slow = simulate(exp.arm, exp.controller, exp.trajectory, exp.disturbances,
                    duration=cfg.duration, sampling_period=cfg.sampling_period,
                    substeps=exp.substeps, x0=exp.x0, compiled=False)  # fmt: skip
    assert res.meta["loop"] == "compiled" and slow.meta["loop"] == "python"
    for name in ("q", "I", "temperature", "v"):
        np.testing.assert_allclose(slow[name], res[name], rtol=1e-12, atol=1e-12)


def test_an_overheating_run_stops_or_is_flagged() -> None:
    hot = (
        "motors.thermal={resistance: 40.0, timeconst: 0.5}",
        "monitor.max_winding_temperature=30",
    )
    with pytest.raises(OverheatingError, match=r"winding of joint 'joint\d' reached 30.*°C at t = "
                       r".*above monitor.max_winding_temperature = 30 °C") as info:  # fmt: skip
        _heating_run(*hot).run()
    partial = info.value.result
    assert partial is not None and partial.meta["status"] == "failed"
    assert float(partial["temperature"].max()) <= 30.0 < float(partial.final_state[9:].max())
    flagged = _heating_run(*hot, "monitor.overheating=flag").run()
    from voltarm.analysis.metrics import summary

    out = summary(flagged)
    assert flagged.completed and out["overheated"] is True
    assert out["winding_temperature_max_c"] > 30.0
    from voltarm.analysis.figures import FigureStyle, figure_names, windings
    from voltarm.analysis.metrics import format_table

    assert re.search(r"overheated\s+yes\s+-\s+a winding passed monitor", format_table(out))
    assert "windings" in figure_names(flagged)
    (ax,) = windings(flagged, FigureStyle()).axes  # each motor's recorded temperature, the limit
    for i in range(3):
        np.testing.assert_array_equal(ax.lines[i].get_ydata(), flagged["temperature"][:, i])
    assert np.asarray(ax.lines[3].get_ydata()).tolist() == [30.0, 30.0]
    assert (
        summary(_heating_run(hot[0], "monitor.max_winding_temperature=900").run())["overheated"]
        is False
    )
