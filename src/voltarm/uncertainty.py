"""Plant-side uncertainty the controller does not know.

The controller is always built from the nominal robot and motor table; these functions make the
*plant* differ from them: a payload at the tool, scaled link masses, scaled motor parameters,
joint friction (:func:`~voltarm.plants.electric_arm` arguments), and an imperfect sensor between
the plant and the controller (:class:`Sensor`: noise, encoder quantisation, a delay of whole
ticks).

The ranges of these values are stated once, here (:data:`PayloadMass`, :data:`LinkMassScale`,
:data:`SensorNoise`, :data:`Quantization`, :data:`DelayTicks`): the schema types the keys of
``uncertainty:`` with them, and the functions check their arguments against them, so that a
Python caller meets the rule a config file does, as a :class:`~voltarm.errors.ConfigError`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from functools import cache
from typing import Any

import numpy as np
import pinocchio as pin
from pydantic import NonNegativeFloat, NonNegativeInt, PositiveFloat, TypeAdapter, ValidationError

from voltarm.actuators import PARAMETERS, MotorBank
from voltarm.errors import ConfigError
from voltarm.kernels.sensor import SensorKernel, sense
from voltarm.robot import Robot

FloatArray = np.ndarray

#: A payload at the task frame [kg]: >= 0.
PayloadMass = NonNegativeFloat
#: The factor on every link's mass and inertia: > 0.
LinkMassScale = PositiveFloat
#: The standard deviation of a sensor's white noise [rad, m; rad/s, m/s]: >= 0.
SensorNoise = NonNegativeFloat
#: An encoder's resolution [rad, m]: >= 0 (0: none).
Quantization = NonNegativeFloat
#: A measurement delay in whole ticks: >= 0.
DelayTicks = NonNegativeInt


@cache
def _adapter(kind: Any) -> TypeAdapter[Any]:
    return TypeAdapter(kind)


def check_range(value: Any, kind: Any, key: str) -> None:
    """Refuse a value outside its range (one of the types above).

    Raises:
        ConfigError: ``uncertainty.<key>: <what is wrong> (got <value>)``.
    """
    try:
        _adapter(kind).validate_python(value)
    except ValidationError as exc:
        msg = exc.errors()[0]["msg"]
        raise ConfigError(f"uncertainty.{key}: {msg} (got {value!r})") from None


def perturbed_rigid_body(
    robot: Robot, payload_mass: float = 0.0, link_mass_scale: float = 1.0
) -> pin.Model:
    """A copy of the robot's model with every link's mass and inertia scaled by
    ``link_mass_scale`` and a point mass ``payload_mass`` [kg] at the task frame's origin.

    Raises:
        ConfigError: If ``payload_mass`` < 0 or ``link_mass_scale`` <= 0.
    """
    check_range(payload_mass, PayloadMass, "payload_mass")
    check_range(link_mass_scale, LinkMassScale, "link_mass_scale")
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
    scaled = MotorBank.create(
        joint_names=motors.joint_names,
        source="the motors scaled by uncertainty.motor_scale",
        **params,
    )
    return dataclasses.replace(scaled, thermal=motors.thermal, limits=motors.limits,
                               cogging=motors.cogging, lugre=motors.lugre)  # fmt: skip


#: The most memory the sensor's delay line may take [bytes]: it holds ``delay_ticks + 1``
#: measurements of ``2 n`` floats, allocated whole before the run (a delay of 1e9 ticks asked
#: for 44.7 GiB).
DELAY_LINE_MAX_BYTES = 1_000_000_000


def joint_values(value: Any, names: Sequence[str], key: str) -> FloatArray:
    """One value >= 0 per joint from a scalar, a list (one per joint) or a mapping joint ->
    value, for the ``uncertainty.<key>`` of a config (friction coefficients).

    Raises:
        ConfigError: A list of the wrong length, a mapping without every joint or with another
            name, or a negative value; naming the key and the joints.
    """
    n = len(names)
    joints = ", ".join(names)
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in names]
        if unknown or len(value) != n:
            problem = f"no joint {unknown[0]!r}" if unknown else "a joint is missing"
            raise ConfigError(f"uncertainty.{key}: {problem}; give every joint of {joints}")
        value = [value[j] for j in names]
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape != (n,)):
        raise ConfigError(
            f"uncertainty.{key}: {arr.size} values for {n} joints ({joints}): give one value, "
            "one per joint, or a mapping joint -> value"
        )
    arr = np.broadcast_to(arr, (n,)).copy()
    if np.any(arr < 0):
        raise ConfigError(f"uncertainty.{key}: friction must be >= 0, got {arr.tolist()}")
    return arr


class Sensor:
    """What the controller measures of the plant's ``q, qd``.

    Args:
        n: Number of joints.
        noise_q: Standard deviation of white noise on q [rad or m].
        noise_qd: Standard deviation of white noise on qd [rad/s or m/s].
        quantization: Encoder resolution on q [rad or m] (0: none); qd is not quantised.
        delay_ticks: The controller sees the measurement of ``delay_ticks`` ticks ago.
        seed: Seed of the noise.

    Raises:
        ConfigError: If a value is out of its range, or the delay line would take more than
            :data:`DELAY_LINE_MAX_BYTES`.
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
        check_range(noise_q, SensorNoise, "sensor.noise_q")
        check_range(noise_qd, SensorNoise, "sensor.noise_qd")
        check_range(quantization, Quantization, "sensor.quantization")
        check_range(delay_ticks, DelayTicks, "sensor.delay_ticks")
        line = (int(delay_ticks) + 1) * 2 * n * 8
        if line > DELAY_LINE_MAX_BYTES:
            most = DELAY_LINE_MAX_BYTES // (16 * max(n, 1)) - 1
            raise ConfigError(
                f"uncertainty.sensor.delay_ticks: {delay_ticks} ticks would need a delay line of "
                f"{line / 1e9:.3g} GB for {n} joints; at most {most} ticks "
                f"({DELAY_LINE_MAX_BYTES / 1e9:g} GB)"
            )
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
