"""The cogging torque of each motor, with the keys of MuJoCo ``dcmotor``'s ``cogging``.

Per motor (docs/model.md, "Cogging"): the torque ``amplitude sin(poles theta + phase)`` at the
motor shaft, ``theta = q / r`` the motor's angle, adds to the electromagnetic torque (outside the
drive's torque limit); the joint sees it divided by ``r``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.actuators.thermal import given_keys, joint_array
from voltarm.errors import MotorParameterError

FloatArray = np.ndarray

#: Key -> (description, unit, lowest, highest).
COGGING_KEYS: dict[str, tuple[str, str, float, float]] = {
    "amplitude": ("peak cogging torque at the motor shaft", "N m", 0.0, 1e6),
    "poles": ("periods of the cogging torque per motor revolution", "-", 0.0, 1e4),
    "phase": ("phase of the cogging torque", "rad", -1e3, 1e3),
}


@dataclass(frozen=True)
class Cogging:
    """The cogging torque per motor, read-only (n,) arrays.

    Attributes:
        amplitude: Peak torque at the motor shaft [N m]. poles: Periods per motor revolution
            [-]. phase: Phase at ``theta = 0`` [rad].
    """

    amplitude: FloatArray
    poles: FloatArray
    phase: FloatArray

    @classmethod
    def create(
        cls, joint_names: Sequence[str], source: str = "motors.cogging", **keys: Any
    ) -> Cogging:
        """The model from :data:`COGGING_KEYS` (``amplitude`` and ``poles`` required,
        ``phase`` 0 by default).

        Raises:
            MotorParameterError: On an unknown or missing key, or a value out of range.
        """
        given = given_keys("cogging", keys, tuple(COGGING_KEYS), source)
        for key in ("amplitude", "poles"):
            if key not in given:
                raise MotorParameterError(f"cogging.{key}", "missing",
                                          "give amplitude [N m] and poles", source)  # fmt: skip
        arrays = {}
        for key, (_, unit, low, high) in COGGING_KEYS.items():
            arrays[key] = joint_array(given.get(key, 0.0), f"cogging.{key}", len(joint_names),
                                      joint_names, source, (low, high), unit,
                                      strict_low=key == "poles")  # fmt: skip
        return cls(**arrays)

    def torque(self, theta: FloatArray) -> FloatArray:
        """``amplitude sin(poles theta + phase)`` at the motor shafts [N m]."""
        return self.amplitude * np.sin(self.poles * theta + self.phase)

    def energy(self, theta: FloatArray) -> float:
        """Its potential ``sum amplitude / poles cos(poles theta + phase)`` [J] (the torque is
        minus its gradient)."""
        return float(np.sum(self.amplitude / self.poles * np.cos(self.poles * theta + self.phase)))
