"""LuGre friction (``motors.lugre``) against independent truth: the bristle's step against an
independent stiff integration, its closed forms (pre-sliding spring, steady sliding on the
Stribeck curve), the energy balance, the step's convergence, the two backends, and the config's
errors. MuJoCo's ``dcmotor`` is in tests/test_motors_mujoco.py."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from conftest import CONFIGS
from power_balance import energy_balance
from voltarm import ElectricArm, MotorBank, Robot
from voltarm.actuators.lugre import LuGre
from voltarm.actuators.thermal import Thermal
from voltarm.config import load_config
from voltarm.errors import ConfigError, MotorParameterError
from voltarm.experiment import Experiment, build_motors, build_plant, build_robot
from voltarm.kernels import bristle
from voltarm.sim.lumped import lumped_truth
from voltarm.sim.step_size import choose_step

GEAR = 0.01  # docs/scara.md, written out here
S0, S1, FC, FS, VS = 50.0, 0.05, 5e-3, 8e-3, 1.0  # a mild LuGre: MuJoCo's explicit stages hold
MILD: dict[str, Any] = {"stiffness": S0, "damping": S1, "coulomb": FC, "static": FS,
                        "stribeck": VS}  # fmt: skip


def _g(w: float) -> float:
    return FC + (FS - FC) * np.exp(-((w / VS) ** 2))


def _exact_step(z0: float, w: float, h: float) -> tuple[float, float]:
    """The deflection after h at the held speed w and the mean of ``S0 z + S1 dz/dt`` over the
    step, by a stiff integrator (Radau) of ``dz/dt = w - S0 |w| z / g(w)`` and of the torque's
    integral: no formula of the code."""

    def f(t: float, y: np.ndarray) -> list[float]:
        zd = w - S0 * abs(w) * y[0] / _g(w)
        return [zd, S0 * y[0] + S1 * zd]

    sol = solve_ivp(f, (0.0, h), [z0, 0.0], method="Radau", rtol=1e-12, atol=1e-20)
    return float(sol.y[0, -1]), float(sol.y[1, -1] / h)


@pytest.mark.parametrize("w", [0.0, 1e-6, 0.3, -2.0, 40.0, -300.0])
@pytest.mark.parametrize("h", [1e-6, 2.5e-4])
def test_a_step_of_the_bristle_is_the_exact_solution_for_a_held_speed(w: float, h: float) -> None:
    """From ``a h`` near 0 to ``-1e3`` (300 rad/s): the numpy model and the compiled kernel,
    against Radau."""
    lg = LuGre.create(("j",), **MILD)
    for z0 in (0.0, 1.2e-4, -1.6e-4):
        z_end, mean = _exact_step(z0, w, h)
        scale = FS / S0
        assert abs(float(lg.advance(np.array([z0]), np.array([w]), h)[0]) - z_end) < 1e-9 * scale
        assert abs(bristle.advance(z0, w, h, S0, FC, FS, VS) - z_end) < 1e-9 * scale
        got = float(lg.mean_torque(np.array([z0]), np.array([w]), h)[0])
        assert abs(got - mean) < 1e-7 * FS, (z0, w, h, got, mean)
        assert abs(bristle.mean_torque(z0, w, h, S0, S1, FC, FS, VS) - mean) < 1e-7 * FS


def test_at_h_zero_the_torque_is_the_instantaneous_one() -> None:
    lg = LuGre.create(("j",), **MILD)
    z, w = np.array([1e-4]), np.array([0.7])
    zd = w - S0 * np.abs(w) * z / _g(0.7)
    assert lg.mean_torque(z, w, 0.0)[0] == pytest.approx(float(S0 * z[0] + S1 * zd[0]), rel=1e-14)
    assert lg.rate(z, w)[0] == pytest.approx(float(zd[0]), rel=1e-14)


@pytest.mark.parametrize("w", [0.05, 0.5, 1.0, 3.0, -20.0])
def test_sliding_steadily_the_torque_settles_on_the_stribeck_curve(w: float) -> None:
    """At a constant speed the bristles settle at ``g(w) sign(w) / S0`` and the torque at
    ``g(w) sign(w)``: from static at the break-away to Coulomb (closed form of the ODE's steady
    state)."""
    lg = LuGre.create(("j",), **MILD)
    z = np.zeros(1)
    h = 1e-4
    for _ in range(int(50.0 / (S0 * abs(w) / FS) / h) + 10):  # 50 time constants
        z = lg.advance(z, np.array([w]), h)
    assert z[0] == pytest.approx(np.sign(w) * _g(w) / S0, rel=1e-9)
    assert lg.mean_torque(z, np.array([w]), h)[0] == pytest.approx(np.sign(w) * _g(w), rel=1e-9)


def _stiff(scara_motors: MotorBank, joint_names: tuple[str, ...], **keys: Any) -> MotorBank:
    return dataclasses.replace(scara_motors, lugre=LuGre.create(joint_names, **keys))


@pytest.mark.parametrize("backend", ["compiled", "pinocchio"])
def test_below_the_break_away_the_bristles_hold_gravity_as_a_spring(
    scara: Robot, scara_motors: MotorBank, backend: str
) -> None:
    """No voltage, a static torque far above the load: the vertical joint3 comes to rest held by
    its bristles, ``S0 z = -r G3`` (G3 from Pinocchio); the horizontal joints do not move."""
    s0 = 1e4
    motors = _stiff(scara_motors, tuple(scara.joint_names), stiffness=s0, damping=1.0,
                    coulomb=1.0, static=2.0, stribeck=0.1)  # fmt: skip
    arm = ElectricArm(scara, motors, backend=backend)
    q0 = np.array([0.2, 0.8, 0.15])
    x = arm.initial_state(q0)
    zero = np.zeros(3)
    for _ in range(500):
        x, status = arm.advance(x, zero, zero, 1e-3, 4)
        assert status == 0
    g3 = float(pin.computeGeneralizedGravity(scara.model, scara.model.createData(), q0)[2])
    assert abs(g3) > 1.0  # [N]: gravity loads joint3
    z = arm.bristle(x)
    assert z is not None
    assert z[2] == pytest.approx(-GEAR * g3 / s0, rel=1e-6)
    assert abs(x[5]) < 1e-12  # at rest
    np.testing.assert_allclose(x[:2], q0[:2], atol=1e-12)


def test_a_step_that_cannot_hold_a_sticking_shaft_is_refused_and_the_smallest_that_can_does(
    scara: Robot, scara_motors: MotorBank
) -> None:
    """Stiffness 1e4, damping 2: the plant's linearisation alone allows 3 substeps, but the
    stages damp the sticking shafts (``2 + 1e4 h / 2`` through the joint inertia) at rates h
    times which reach 3.35 at 4 substeps and 2.47 at 5, against RK4's 2.785. 4 are refused;
    run anyway (the check bypassed) the nudged arm never comes to rest, at 5 it does, its
    bristles carrying gravity."""
    motors = _stiff(scara_motors, tuple(scara.joint_names), stiffness=1e4, damping=2.0,
                    coulomb=1.0, static=2.0, stribeck=0.1)  # fmt: skip
    arm = ElectricArm(scara, motors, backend="compiled")
    q0 = np.array([0.2, 0.8, 0.15])
    rest = arm.initial_state(q0)
    tau_e = np.asarray(motors.L / motors.R)
    with pytest.raises(ConfigError, match="smallest stable value is substeps: 5"):
        choose_step(arm, rest, 1e-3, 4, scara.joint_names, tau_e)
    assert choose_step(arm, rest, 1e-3, 5, scara.joint_names, tau_e).substeps == 5
    x0 = arm.initial_state(q0, [0.01, -0.02, 0.003])  # nudged
    zero = np.zeros(3)
    speed = {}
    for sub in (4, 5):
        x = x0
        for _ in range(1000):
            x, _ = arm.advance(x, zero, zero, 1e-3, sub, False)
        speed[sub] = float(np.max(np.abs(x[3:6])))
    assert speed[4] > 1e-5 and speed[5] < 1e-9, speed  # [rad/s, m/s]
    g3 = float(pin.computeGeneralizedGravity(scara.model, scara.model.createData(), q0)[2])
    z = arm.bristle(x)
    assert z is not None and z[2] == pytest.approx(-GEAR * g3 / 1e4, rel=1e-6)


def test_energy_balance_with_lugre(scara: Robot, scara_motors: MotorBank) -> None:
    """v I = R I^2 + damping (LuGre's work less its bristles' stored energy) + d/dt(kinetic +
    potential + magnetic + the bristles' S0 z^2 / 2), over 0.3 s of voltages that stick and
    slide, integrated by LSODA (the bristle equation is stiff)."""
    arm = ElectricArm(scara, _stiff(scara_motors, tuple(scara.joint_names), **MILD),
                      backend="pinocchio")  # fmt: skip

    def volts(t: float) -> np.ndarray:
        return np.array([12 * np.sin(9 * t), -8 * np.cos(7 * t) + 2, 3 * np.sin(11 * t + 0.3)])

    run = energy_balance(arm, arm.initial_state(np.array([0.2, 0.8, 0.15])), volts, 0.3, None)
    assert np.max(run.peak[9:12]) > 0.5 * FC / S0  # the bristles were loaded
    assert run.error < 1e-6, run


@pytest.mark.parametrize("backend", ["compiled", "pinocchio"])
def test_a_stiff_lugre_step_converges(scara: Robot, scara_motors: MotorBank, backend: str) -> None:
    """A stiff LuGre (bristle rates to 3e8 1/s at 300 rad/s, far beyond any explicit step):
    4 substeps of 250 us against 64, under voltages that reverse the joints, over 1 s (0.1 s
    on the numpy backend). MuJoCo's explicit stages fail here: tests/test_motors_mujoco.py."""
    motors = _stiff(scara_motors, tuple(scara.joint_names), stiffness=1e4, damping=0.5,
                    coulomb=5e-3, static=8e-3, stribeck=1.0)  # fmt: skip
    arm = ElectricArm(scara, motors, backend=backend)
    zero = np.zeros(3)
    runs = []
    for sub in (4, 64):
        x = arm.initial_state(np.array([0.2, 0.8, 0.15]))
        for k in range(1000 if backend == "compiled" else 100):
            t = k * 1e-3
            v = np.array([12 * np.sin(9 * t), -8 * np.cos(7 * t) + 2, 10 * np.sin(11 * t)])
            x, _ = arm.advance(x, v, zero, 1e-3, sub, False)
        runs.append(x)
    assert np.all(np.isfinite(runs[0]))
    assert np.max(np.abs(runs[0][:3] - runs[1][:3])) < 1e-6  # [rad, m]


def test_the_two_backends_take_the_same_step(scara: Robot, scara_motors: MotorBank) -> None:
    motors = _stiff(scara_motors, tuple(scara.joint_names), **MILD)
    compiled = ElectricArm(scara, motors, backend="compiled")
    numpy = ElectricArm(scara, motors, backend="pinocchio")
    x = compiled.initial_state(np.array([0.2, 0.8, 0.15]), [3.0, -2.0, 0.1], [1.0, 0.0, -1.0])
    x[9:] = [1e-4, -5e-5, 0.0]
    v, zero = np.array([10.0, -4.0, 3.0]), np.zeros(3)
    a, _ = compiled.advance(x, v, zero, 1e-3, 4)
    b, _ = numpy.advance(x, v, zero, 1e-3, 4)
    np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-16)
    np.testing.assert_allclose(compiled.derivative(x, v, zero), numpy.derivative(x, v, zero),
                               rtol=1e-11, atol=1e-10)  # fmt: skip


def test_a_config_with_lugre_runs_records_the_bristles_and_the_check_names_what_it_omits() -> (
    None
):  # fmt: skip
    sets = [f"motors.lugre.{k}={v}" for k, v in MILD.items()]
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=0.5", *sets]))
    assert exp.arm.state_blocks == ("q", "qd", "I", "z")
    result = exp.run()
    assert result.completed
    z = np.asarray(result["bristle"])
    assert z.shape == (500, 3)
    assert np.max(np.abs(z)) > 0.5 * FC / S0  # [rad]: the bristles carried the friction
    assert np.max(np.abs(z)) <= FS / S0 * (1 + 1e-9)  # never beyond the break-away
    report = exp.check()
    assert report is not None
    assert "LuGre friction" in report.not_modelled_line()


@pytest.mark.parametrize(
    ("sets", "words"),
    [
        (["motors.lugre.coulomb=0.005"], "lugre.stiffness"),
        (
            [
                "motors.lugre.stiffness=50",
                "motors.lugre.coulomb=0.005",
                "motors.lugre.static=0.001",
            ],
            "below coulomb",
        ),
        (
            ["motors.lugre.stiffness=50", "motors.lugre.coulomb=0.005", "motors.lugre.static=0.01"],
            "lugre.stribeck",
        ),
        (["motors.lugre.stiffness=-1", "motors.lugre.coulomb=0.005"], "lugre.stiffness"),
        (["motors.lugre.stiffnes=50"], "stiffnes"),
    ],
)
def test_a_bad_lugre_section_is_refused_in_one_line(sets: list[str], words: str) -> None:
    with pytest.raises((ConfigError, MotorParameterError)) as info:
        Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", sets))
    message = str(info.value)
    assert words in message and "\n" not in message, message


def test_psi_sees_the_lugre_torque_of_the_recorded_bristles() -> None:
    """The record's lumped uncertainty takes the plant's whole state, bristles included: the
    Pinocchio backend's psi of the recorded rows (its own LuGre torque, in numpy) is the
    compiled run's, and without the bristles it would be off by more than rounding."""
    sets = [f"motors.lugre.{k}={v}" for k, v in MILD.items()]
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=0.3", *sets]))
    result = exp.run()
    loaded = load_config(CONFIGS / "scara_sim1.yaml",
                         ["duration=0.3", "integration.backend=pinocchio", *sets])  # fmt: skip
    robot = build_robot(loaded)
    arm, _ = build_plant(loaded, robot, build_motors(loaded, robot))
    lumped = lumped_truth(arm, exp.controller)
    assert lumped is not None and arm.backend == "pinocchio"
    q, qd, current, v, phi = (result[k] for k in ("q", "qd", "I", "v", "phi"))
    psi = lumped.fill(q, qd, current, v, phi, (result["bristle"],))
    np.testing.assert_allclose(psi, result["psi"], rtol=1e-9, atol=1e-9)
    without = lumped.fill(q, qd, current, v, phi)  # a 3 n state: no LuGre torque
    assert np.max(np.abs(without - result["psi"])) > 1e-4  # [V]


def test_a_3n_state_has_neither_heating_nor_lugre_on_either_backend(
    scara: Robot, scara_motors: MotorBank
) -> None:
    """The linearised loop's ``[q, qd, I]``: both backends take the resistance R and no bristles,
    as the plain plant does (the compiled RK4 works on x's length of its workspace)."""
    th = Thermal.create(scara.joint_names, resistance=10.0, timeconst=30.0)
    motors = dataclasses.replace(_stiff(scara_motors, tuple(scara.joint_names), **MILD),
                                 thermal=th)  # fmt: skip
    x = np.array([0.2, 0.8, 0.15, 1.0, -0.5, 0.02, 2.0, -1.0, 0.5])
    v, zero = np.array([10.0, -4.0, 3.0]), np.zeros(3)
    plain = ElectricArm(scara, scara_motors, backend="pinocchio").integrate(x, v, zero, 1e-3, 4)
    for backend in ("compiled", "pinocchio"):
        arm = ElectricArm(scara, motors, backend=backend)
        assert arm.state_size == 15
        np.testing.assert_allclose(arm.integrate(x, v, zero, 1e-3, 4), plain, rtol=1e-11,
                                   atol=1e-14)  # fmt: skip
