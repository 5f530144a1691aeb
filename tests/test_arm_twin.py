"""An electric arm's Pinocchio twin (:meth:`voltarm.plants.ElectricArm.reference`), on which
:func:`voltarm.sim.step_size.choose_step` linearises the plant: the same step as on the arm's
own compiled derivative, built from the arm's own copies, and not taken for an arm whose class
has a derivative of its own."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from voltarm import ElectricArm, MotorBank, Robot
from voltarm.actuators.lugre import LuGre
from voltarm.actuators.thermal import Thermal
from voltarm.sim.step_size import StepChoice, choose_step
from voltarm.uncertainty import perturbed_rigid_body


def _lugre_thermal(scara: Robot, motors: MotorBank) -> MotorBank:
    names = tuple(scara.joint_names)
    return dataclasses.replace(
        motors,
        lugre=LuGre.create(names, stiffness=50.0, damping=0.05, coulomb=5e-3, static=8e-3,
                           stribeck=1.0),
        thermal=Thermal.create(names, resistance=10.0, timeconst=30.0),
    )  # fmt: skip


def _fields(choice: StepChoice) -> tuple[Any, ...]:
    return (choice.substeps, choice.auto_substeps, choice.smallest_stable, choice.joint,
            choice.entry, choice.auto)  # fmt: skip


@pytest.mark.parametrize("kind", ["plain", "friction", "payload", "lugre_thermal"])
def test_choose_step_on_a_compiled_arm_is_the_step_of_its_own_derivative(
    kind: str, scara: Robot, scara_motors: MotorBank
) -> None:
    """The compiled arm's step is chosen on its Pinocchio twin (``reference()``): the same
    substeps, auto substeps and smallest stable count as on the twin itself and as on the arm's
    own compiled derivative (what ``choose_step`` linearised before), with ``auto`` and with
    the smallest stable count configured (the boundary); the twin has the arm's friction,
    rigid body and motors."""
    motors = _lugre_thermal(scara, scara_motors) if kind == "lugre_thermal" else scara_motors
    options: dict[str, Any] = {}
    if kind == "friction":  # a stiff Coulomb: a mechanical mode faster than the circuits
        options = {"viscous": np.array([0.5, 0.2, 5.0]), "coulomb": np.array([0.0, 0.0, 200.0])}
    elif kind == "payload":
        options = {"rigid_body": perturbed_rigid_body(scara, 2.0, 1.2)}
    arm = ElectricArm(scara, motors, backend="compiled", **options)
    twin = arm.reference()
    assert arm.backend == "compiled" and twin.backend == "pinocchio" and twin is not arm
    assert twin.reference() is twin and twin.state_blocks == arm.state_blocks
    x0 = arm.initial_state(np.array([0.3, 1.2, 0.2]), [0.4, -0.3, 0.0], [1.0, -2.0, 0.5])
    v, phi = np.array([10.0, -4.0, 3.0]), np.array([0.5, 0.0, -0.2])
    np.testing.assert_allclose(twin.derivative(x0, v, phi), arm.derivative(x0, v, phi),
                               rtol=1e-9, atol=1e-9)  # fmt: skip
    tau = np.asarray(motors.L) / np.asarray(motors.R)
    names = scara.joint_names
    own = SimpleNamespace(n=arm.n, state_blocks=arm.state_blocks, derivative=arm.derivative,
                          lugre_stage_rates=arm.lugre_stage_rates)  # no reference()  # fmt: skip
    auto = choose_step(own, x0, 1e-3, None, names, tau)
    for substeps in (None, auto.smallest_stable):
        on_arm = choose_step(arm, x0, 1e-3, substeps, names, tau)
        on_twin = choose_step(twin, x0, 1e-3, substeps, names, tau)
        on_own = choose_step(own, x0, 1e-3, substeps, names, tau)
        assert _fields(on_arm) == _fields(on_twin) == _fields(on_own), substeps
        assert on_arm.rate == pytest.approx(on_own.rate, rel=1e-6)
        assert on_arm.gain == pytest.approx(on_own.gain, rel=1e-6, abs=1e-12)
    if kind == "friction":  # the twin kept the friction: its mode is the fastest
        assert auto.entry == "qd" and auto.joint == "joint3" and auto.rate > 10.0 / tau[0]
        assert auto.smallest_stable > 1


def test_the_twin_is_built_from_the_arm_own_copies_and_a_derivative_of_its_own_is_kept(
    scara: Robot, scara_motors: MotorBank
) -> None:
    """``reference()`` reads the arm's copies, not the caller's arrays (changed after the arm
    was built, they would have been read too late); a subclass with a derivative of its own is
    its own reference (a Pinocchio twin would drop what it adds)."""
    viscous = np.array([0.5, 0.2, 5.0])
    arm = ElectricArm(scara, scara_motors, backend="compiled", viscous=viscous)
    x0 = arm.initial_state(np.array([0.3, 1.2, 0.2]), [0.4, -0.3, 0.2], [1.0, -2.0, 0.5])
    zero = np.zeros(3)
    before = arm.reference().derivative(x0, zero, zero)
    viscous[:] = 0.0  # the caller's array, after the build
    np.testing.assert_array_equal(arm.reference().derivative(x0, zero, zero), before)
    np.testing.assert_allclose(before, arm.derivative(x0, zero, zero), rtol=1e-9, atol=1e-9)

    class Damped(type(arm)):  # type: ignore[misc]
        def derivative(self, x: Any, v: Any, phi: Any) -> Any:
            out = super().derivative(x, v, phi)
            out[self.n : 2 * self.n] -= 50.0 * x[self.n : 2 * self.n]
            return out

    damped = Damped(scara, scara_motors)
    assert damped.reference() is damped
