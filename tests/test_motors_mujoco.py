"""Heating and drive limits against MuJoCo's ``dcmotor`` (``bench/mujoco_plant.py``), open loop
under the voltages Simulation 1 recorded: joint positions to 1e-4 rad over 2 s, winding
temperatures to 0.05 K over 60 s; and where the two differ on purpose (docs/model.md), that the
difference is the documented one."""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import CONFIGS, ROOT
from voltarm import MotorBank
from voltarm.actuators.cogging import Cogging
from voltarm.actuators.limits import DriveLimits
from voltarm.actuators.lugre import LuGre
from voltarm.actuators.thermal import Thermal
from voltarm.config import load_config
from voltarm.experiment import Experiment
from voltarm.plants import ElectricArm, electric_arm

pytest.importorskip("mujoco")  # a test dependency (the test extra): present in CI
sys.path.insert(0, str(ROOT / "bench"))
try:
    from mujoco_plant import MujocoArm
finally:
    sys.path.remove(str(ROOT / "bench"))


@cache
def _recorded() -> tuple[Experiment, np.ndarray]:
    """Simulation 1 and the voltages its amplifier applied over its 12 s."""
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml"))
    return exp, np.array(exp.run()["v"])


def _open_loop(
    motors: MotorBank, seconds: float, start: Callable[[ElectricArm], np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Both plants driven by the recorded voltages (repeated), from Simulation 1's start: the
    states of voltarm's compiled plant and MuJoCo's, (ticks, state) each."""
    exp, volts = _recorded()
    T, sub = exp.loaded.config.sampling_period, exp.substeps
    arm = electric_arm(exp.robot, motors, backend="compiled")
    mj = MujocoArm(exp.robot, motors, T, sub)
    xa = arm.initial_state(exp.x0[:3]) if start is None else start(arm)
    xm = mj.check_state(xa.copy())
    zero = np.zeros(arm.n)
    ours, theirs = [], []
    for k in range(round(seconds / T)):
        v = volts[k % volts.shape[0]]
        xa, _ = arm.advance(xa, v, zero, T, sub, False)
        xm, _ = mj.advance(xm, v, zero, T, sub, False)
        ours.append(xa)
        theirs.append(xm)
    return np.array(ours), np.array(theirs)


def _motors(**features: Any) -> MotorBank:
    exp, _ = _recorded()
    return dataclasses.replace(exp.motors, **features)


def _thermal(**keys: Any) -> Thermal:
    exp, _ = _recorded()
    return Thermal.create(exp.robot.joint_names, **keys)


def _limits(**keys: Any) -> DriveLimits:
    exp, _ = _recorded()
    return DriveLimits.create(exp.robot.joint_names, **keys)


HEATING: dict[str, Any] = {
    "resistance": 10.0,
    "timeconst": 30.0,
    "tempcoef": 0.0039,
    "reftemp": 25.0,
}


def test_heating_agrees_with_mujoco_over_2_s() -> None:
    ours, theirs = _open_loop(_motors(thermal=_thermal(**HEATING)), 2.0)
    assert np.max(np.abs(ours[:, :3] - theirs[:, :3])) < 1e-4  # [rad, m]
    assert np.max(np.abs(ours[:, 9:] - theirs[:, 9:])) < 0.05  # [K]
    assert np.max(ours[:, 9:]) > 25.3  # the windings heated


@pytest.mark.slow
def test_winding_temperatures_agree_with_mujoco_over_60_s() -> None:
    ours, theirs = _open_loop(_motors(thermal=_thermal(**HEATING)), 60.0)
    rise = float(np.max(ours[:, 9:] - 25.0))
    assert rise > 5.0  # [K]
    assert np.max(np.abs(ours[:, 9:] - theirs[:, 9:])) < 0.05  # [K]


def test_torque_and_current_rate_limits_agree_with_mujoco_over_2_s() -> None:
    ours, theirs = _open_loop(_motors(limits=_limits(torque=0.4, current_rate=500.0)), 2.0)
    assert np.max(np.abs(ours[:, :3] - theirs[:, :3])) < 1e-4
    km = 0.26
    assert np.max(np.abs(km * ours[:, 6:9])) > 0.4  # the torque limit acted


def test_cogging_agrees_with_mujoco_over_2_s() -> None:
    exp, _ = _recorded()
    cogging = Cogging.create(exp.robot.joint_names, amplitude=0.05, poles=6, phase=0.3)
    ours, theirs = _open_loop(_motors(cogging=cogging), 2.0)
    plain, _ = _open_loop(_motors(), 2.0)
    assert np.max(np.abs(ours[:, :3] - theirs[:, :3])) < 1e-4
    assert np.max(np.abs(ours[:, :3] - plain[:, :3])) > 1e-3  # the cogging moved the arm


def _lugre(**keys: Any) -> LuGre:
    exp, _ = _recorded()
    return LuGre.create(exp.robot.joint_names, **keys)


def test_lugre_friction_agrees_with_mujoco_over_2_s() -> None:
    """A mild LuGre (stiffness 50 N m/rad, damping 0.05 N m s/rad at the shafts), where
    MuJoCo's RK4 stages, which take the bristle explicitly, hold."""
    lugre = _lugre(stiffness=50.0, damping=0.05, coulomb=5e-3, static=8e-3, stribeck=1.0)
    ours, theirs = _open_loop(_motors(lugre=lugre), 2.0)
    plain, _ = _open_loop(_motors(), 2.0)
    assert np.max(np.abs(ours[:, :3] - theirs[:, :3])) < 1e-4  # [rad, m]
    assert np.max(np.abs(ours[:, :3] - plain[:, :3])) > 1e-3  # the friction moved the arm
    assert np.max(np.abs(ours[:, 9:])) > 0.5 * 5e-3 / 50.0  # [rad]: the bristles were loaded


def test_heating_and_lugre_together_agree_with_mujoco_over_2_s() -> None:
    """State ``[q, qd, I, T, z]`` (MuJoCo's activations per motor: temperature, bristle,
    current)."""
    lugre = _lugre(stiffness=50.0, damping=0.05, coulomb=5e-3, static=8e-3, stribeck=1.0)
    ours, theirs = _open_loop(_motors(thermal=_thermal(**HEATING), lugre=lugre), 2.0)
    assert ours.shape[1] == 15
    assert np.max(np.abs(ours[:, :3] - theirs[:, :3])) < 1e-4  # [rad, m]
    assert np.max(np.abs(ours[:, 9:12] - theirs[:, 9:12])) < 0.05  # [K]
    # the bristles [rad]: the two steps differ while they load (1.5e-5 in the first tick, and
    # at reversals; the deflection is up to 1.6e-4), and agree to 1e-9 while the shafts slide
    bristles = np.abs(ours[:, 12:] - theirs[:, 12:])
    assert np.max(bristles) < 2e-5 and np.median(bristles) < 1e-8, np.median(bristles)


@pytest.mark.slow
def test_where_mujoco_s_explicit_stages_fail_voltarm_agrees_with_mujoco_at_a_finer_step(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """docs/model.md: MuJoCo's RK4 stages evaluate ``dz/dt = w - stiffness |w| z / g`` explicitly,
    so at stiffness 1e3 N m/rad (bristle rates of 1e8 1/s) its 4 substeps of Simulation 1 blow
    up within the first ticks (MuJoCo warns that the simulation is unstable and resets its
    state), while voltarm's exact bristle step is within 1e-4 rad of MuJoCo at 16 times finer
    steps, where MuJoCo holds."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT here
    exp, volts = _recorded()
    motors = _motors(lugre=_lugre(stiffness=1e3, damping=0.5, coulomb=5e-3, static=8e-3,
                                  stribeck=1.0))  # fmt: skip
    T, sub = exp.loaded.config.sampling_period, exp.substeps
    arm = electric_arm(exp.robot, motors, backend="compiled")
    coarse, fine = MujocoArm(exp.robot, motors, T, sub), MujocoArm(exp.robot, motors, T, 16 * sub)
    xa = arm.initial_state(exp.x0[:3])
    xc, xf = coarse.check_state(xa.copy()), fine.check_state(xa.copy())
    zero = np.zeros(arm.n)
    ours_vs_fine, coarse_vs_fine = 0.0, 0.0
    for k in range(2000):
        xa, _ = arm.advance(xa, volts[k], zero, T, sub, False)
        xc, _ = coarse.advance(xc, volts[k], zero, T, sub, False)
        xf, _ = fine.advance(xf, volts[k], zero, T, 16 * sub, False)
        ours_vs_fine = max(ours_vs_fine, float(np.max(np.abs(xa[:3] - xf[:3]))))
        coarse_vs_fine = max(coarse_vs_fine, float(np.nan_to_num(np.max(np.abs(xc[:3] - xf[:3])),
                                                                 nan=np.inf)))  # fmt: skip
    assert ours_vs_fine < 1e-4, ours_vs_fine
    assert coarse_vs_fine > 0.1, coarse_vs_fine


def _mujoco_lugre_rules(arm: ElectricArm, x: np.ndarray, v: np.ndarray, h: float, steps: int) -> (
    np.ndarray
):  # fmt: skip
    """docs/model.md's account of MuJoCo's LuGre on voltarm's continuous derivative: RK4 stages
    with the bristle's ``dz/dt`` explicit, the current advanced as in :func:`_mujoco_rules`, and
    the bristle after the step by the exact held-speed update at the step's starting speed."""
    n, zero = arm.n, np.zeros(arm.n)
    e = arm.electric
    assert e.lugre is not None and e.gear is not None
    te = e.inductance / e.resistance
    for _ in range(steps):
        k1 = arm.derivative(x, v, zero)
        k2 = arm.derivative(x + h / 2 * k1, v, zero)
        k3 = arm.derivative(x + h / 2 * k2, v, zero)
        k4 = arm.derivative(x + h * k3, v, zero)
        slope = (k1 + 2 * k2 + 2 * k3 + k4) / 6
        step = np.full(x.shape, h)
        step[2 * n : 3 * n] = te * (1 - np.exp(-h / te))
        z = e.lugre.advance(x[3 * n :], x[n : 2 * n] / e.gear, h)
        x = x + step * slope
        x[3 * n :] = z
    return x


def test_where_mujoco_s_lugre_differs_the_difference_is_the_documented_one() -> None:
    """Stiffness 50 N m/rad (where MuJoCo's explicit stages hold; at 200 they blow up within
    0.3 s, the rules with them) under the recorded voltages for 0.3 s: MuJoCo follows the rules
    of :func:`_mujoco_lugre_rules` to rounding, while voltarm (its exact bristle step) differs
    from MuJoCo by far more, and by less than the 1e-4 rad they agree to."""
    exp, _ = _recorded()
    motors = _motors(lugre=_lugre(stiffness=50.0, damping=0.05, coulomb=5e-3, static=8e-3,
                                  stribeck=1.0))  # fmt: skip
    arm = electric_arm(exp.robot, motors, backend="pinocchio")
    rules, ours = _rules_against_mujoco(_mujoco_lugre_rules, arm, arm.initial_state(exp.x0[:3]),
                                        300, slice(0, 3))  # fmt: skip
    assert rules < 1e-9, rules  # [rad, m], rounding
    assert 1e3 * rules < ours < 1e-4, (rules, ours)


def test_mujoco_s_current_limit_is_a_torque_limit_and_voltarm_s_limits_the_current() -> None:
    """docs/model.md: MuJoCo's ``saturation`` current bounds the torque ``K I`` (its current runs
    free, and heats); voltarm's drive holds the current. So MuJoCo with ``current = 1.5 A`` is
    voltarm with ``torque = Km 1.5 A``, and voltarm's own current stays within 1.5 A."""
    km = 0.26
    mj_current = _motors(limits=_limits(current=1.5))
    as_torque = _motors(limits=_limits(torque=km * 1.5))
    ours, _ = _open_loop(as_torque, 2.0)
    _, theirs = _open_loop(mj_current, 2.0)
    assert np.max(np.abs(ours[:, :3] - theirs[:, :3])) < 1e-4
    assert np.max(np.abs(theirs[:, 6:9])) > 3.0  # MuJoCo's current is not limited
    held, _ = _open_loop(mj_current, 2.0)
    assert np.max(np.abs(held[:, 6:9])) <= 1.5
    assert np.mean(np.any(np.abs(held[:, 6:9]) >= 1.5 - 1e-6, axis=1)) > 0.01


def _rules_against_mujoco(
    rules: Callable[[ElectricArm, np.ndarray, np.ndarray, float, int], np.ndarray],
    arm: ElectricArm, x0: np.ndarray, ticks: int, entries: slice,
) -> tuple[float, float]:  # fmt: skip
    """Under the recorded voltages from x0 for ``ticks``: the largest difference in ``entries``
    of MuJoCo's state from the documented ``rules`` (integrated on voltarm's derivative), and
    from voltarm's own plant."""
    exp, volts = _recorded()
    T, sub = exp.loaded.config.sampling_period, exp.substeps
    mj = MujocoArm(exp.robot, arm.motors, T, sub)
    xr, xm, xa = x0.copy(), mj.check_state(x0.copy()), x0.copy()
    zero = np.zeros(arm.n)
    by_rules, ours = 0.0, 0.0
    for k in range(ticks):
        xr = rules(arm, xr, volts[k], T / sub, sub)
        xm, _ = mj.advance(xm, volts[k], zero, T, sub, False)
        xa, _ = arm.advance(xa, volts[k], zero, T, sub, False)
        by_rules = max(by_rules, float(np.max(np.abs(xr[entries] - xm[entries]))))
        ours = max(ours, float(np.max(np.abs(xa[entries] - xm[entries]))))
    return by_rules, ours


def _mujoco_rules(arm: ElectricArm, x: np.ndarray, v: np.ndarray, h: float, steps: int) -> (
    np.ndarray
):  # fmt: skip
    """docs/model.md's account of MuJoCo's dcmotor, built on voltarm's derivative: its current
    rate is voltarm's times ``R / R(T)`` (MuJoCo fixes ``te = L / R``, so its inductance is
    ``L R(T) / R``), and its RK4 advances the current by ``te (1 - exp(-h / te))`` times the
    RK4 slope, not h times it."""
    n, zero = arm.n, np.zeros(arm.n)
    e = arm.electric
    te = e.inductance / e.resistance

    def f(y: np.ndarray) -> np.ndarray:
        d = arm.derivative(y, v, zero)
        d[2 * n : 3 * n] *= e.resistance / e.winding_resistance(y[3 * n :])
        return d

    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        slope = (k1 + 2 * k2 + 2 * k3 + k4) / 6
        step = np.full(x.shape, h)
        step[2 * n : 3 * n] = te * (1 - np.exp(-h / te))
        x = x + step * slope
    return x


def test_where_mujoco_differs_the_difference_is_the_documented_one() -> None:
    """A hot winding (100 °C, R(T) 29 % above R) under the recorded voltages for 0.5 s: MuJoCo
    follows the rules of :func:`_mujoco_rules` to rounding; voltarm's currents differ from
    MuJoCo's by far more than that."""
    exp, _ = _recorded()
    motors = _motors(thermal=_thermal(**HEATING))
    arm = electric_arm(exp.robot, motors, backend="pinocchio")
    x0 = arm.initial_state(exp.x0[:3])
    x0[9:] = 100.0
    rules, ours = _rules_against_mujoco(_mujoco_rules, arm, x0, 500, slice(6, 9))
    assert rules < 1e-7, rules  # [A], rounding
    assert ours > 1e5 * rules and ours > 0.05, ours
