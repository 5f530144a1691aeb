"""Plant-side uncertainty the controller does not know.

The controller is always built from the nominal robot and motor table; these functions make the
*plant* differ from them: a payload at the tool, scaled link masses, scaled motor parameters,
joint friction (:class:`~voltarm.plant.ElectricArm` arguments), and an imperfect sensor between
the plant and the controller (:class:`Sensor`: noise, encoder quantisation, a delay of whole
ticks).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from voltarm.actuators import PARAMETERS, MotorBank
from voltarm.errors import ConfigError
from voltarm.kernels.sensor import SensorKernel, sense
from voltarm.robot import Robot

FloatArray = np.ndarray


def perturbed_rigid_body(
    robot: Robot, payload_mass: float = 0.0, link_mass_scale: float = 1.0
) -> pin.Model:
    """A copy of the robot's model with every link's mass and inertia scaled by
    ``link_mass_scale`` and a point mass ``payload_mass`` [kg] at the task frame's origin."""
    if link_mass_scale <= 0 or payload_mass < 0:
        raise ConfigError("uncertainty: link_mass_scale must be > 0 and payload_mass >= 0")
    model = pin.Model(robot.model)
    for j in range(1, model.njoints):
        body = model.inertias[j]
        model.inertias[j] = pin.Inertia(
            body.mass * link_mass_scale, body.lever, body.inertia * link_mass_scale
        )
    if payload_mass > 0:
        frame = model.frames[robot.frame_id]
        point = pin.Inertia(payload_mass, np.zeros(3), np.zeros((3, 3)))
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + frame.placement.act(
            point
        )
    return model


def perturbed_motors(motors: MotorBank, scales: Mapping[str, float]) -> MotorBank:
    """The motor table with each named parameter multiplied by its factor."""
    unknown = sorted(set(scales) - set(PARAMETERS))
    if unknown:
        valid = ", ".join(PARAMETERS)
        raise ConfigError(
            f"uncertainty.motor_scale.{unknown[0]}: unknown parameter; valid: {valid}"
        )
    params: dict[str, Any] = {
        p: np.array(getattr(motors, p)) * float(scales.get(p, 1.0)) for p in PARAMETERS
    }
    return MotorBank.create(joint_names=motors.joint_names, source="perturbed motors", **params)


class Sensor:
    """What the controller measures of the plant's ``q, qd``.

    Args:
        n: Number of joints.
        noise_q: Standard deviation of white noise on q [rad or m].
        noise_qd: Standard deviation of white noise on qd [rad/s or m/s].
        quantization: Encoder resolution on q [rad or m] (0: none); qd is not quantised.
        delay_ticks: The controller sees the measurement of ``delay_ticks`` ticks ago.
        seed: Seed of the noise.
    """

    def __init__(
        self,
        n: int,
        noise_q: float = 0.0,
        noise_qd: float = 0.0,
        quantization: float = 0.0,
        delay_ticks: int = 0,
        seed: int = 0,
    ) -> None:
        if min(noise_q, noise_qd, quantization) < 0 or delay_ticks < 0:
            raise ConfigError("uncertainty.sensor: noise, quantization and delay must be >= 0")
        self.n = n
        self.noise_q = float(noise_q)
        self.noise_qd = float(noise_qd)
        self.quantization = float(quantization)
        self.delay_ticks = int(delay_ticks)
        self.seed = int(seed)
        self.reset()

    @property
    def ideal(self) -> bool:
        """Whether the sensor passes the state through unchanged."""
        return (
            self.noise_q == 0 and self.noise_qd == 0 and self.quantization == 0
            and self.delay_ticks == 0
        )  # fmt: skip

    def reset(self) -> None:
        """Restart the noise and empty the delay line."""
        n = self.n
        self._x = np.zeros(2 * n)
        #: The sensor as the kernels run it (:func:`voltarm.kernels.sensor.sense`), which
        #: :meth:`measure` calls too.
        self.kernel = SensorKernel(
            not self.ideal, self.noise_q, self.noise_qd, self.quantization, self.delay_ticks,
            np.zeros((self.delay_ticks + 1, 2 * n)), np.zeros(1, np.int64), np.zeros(2 * n),
            np.random.default_rng(self.seed),
        )  # fmt: skip

    def measure(self, q: FloatArray, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The measurement the controller gets at this tick (call once per tick): white noise
        on q then on qd (``normal(0, std, n)`` of the seeded generator, in that order, each
        only when its std is > 0), q rounded to the encoder's resolution, then the
        measurement of ``delay_ticks`` ticks ago (the first one until there is one)."""
        n = self.n
        x = self._x
        x[:n] = q
        x[n:] = qd
        out = sense(x, n, self.kernel)
        return out[:n].copy(), out[n:].copy()
