"""The limits a drive enforces, with the keys of MuJoCo ``dcmotor``'s ``saturation``.

Per motor (docs/model.md, "Drive limits"): ``torque`` [N m] bounds the motor's electromagnetic
torque ``Km I`` at its shaft; ``current`` [A] bounds the armature current the drive delivers
(it lowers its voltage so that the current does not rise past the limit, as a drive's current
loop does); ``current_rate`` [A/s] bounds ``|dI/dt|``. A limit left out is infinite.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.actuators.thermal import given_keys, joint_array
from voltarm.errors import MotorParameterError

FloatArray = np.ndarray

#: Key -> (description, unit).
LIMIT_KEYS: dict[str, tuple[str, str]] = {
    "torque": ("largest electromagnetic torque Km I at the motor shaft", "N m"),
    "current": ("largest armature current the drive delivers", "A"),
    "current_rate": ("largest rate of change of the armature current", "A/s"),
}


@dataclass(frozen=True)
class DriveLimits:
    """The drive's limits per motor, read-only (n,) arrays (``inf``: no limit).

    Attributes:
        torque: Bound of ``|Km I|`` [N m]. current: Bound of ``|I|`` [A].
        current_rate: Bound of ``|dI/dt|`` [A/s].
    """

    torque: FloatArray
    current: FloatArray
    current_rate: FloatArray

    @classmethod
    def create(
        cls, joint_names: Sequence[str], source: str = "motors.saturation", **keys: Any
    ) -> DriveLimits:
        """The limits from the keys of :data:`LIMIT_KEYS` (None or absent: no limit).

        Raises:
            MotorParameterError: On an unknown key, no key, or a value not positive.
        """
        if not given_keys("saturation", keys, tuple(LIMIT_KEYS), source):
            raise MotorParameterError(
                "saturation",
                "no limit given",
                f"give one or more of {', '.join(LIMIT_KEYS)}",
                source,
            )
        n = len(joint_names)
        arrays = {}
        for key, (_, unit) in LIMIT_KEYS.items():
            value = keys.get(key)
            arrays[key] = (
                np.full(n, np.inf)
                if value is None
                else joint_array(
                    value,
                    f"saturation.{key}",
                    n,
                    joint_names,
                    source,
                    (0.0, 1e12),
                    unit,
                    strict_low=True,
                )
            )
            arrays[key].setflags(write=False)
        return cls(**arrays)

    def limited(self) -> dict[str, bool]:
        """Which limits are finite on some motor."""
        return {k: bool(np.isfinite(getattr(self, k)).any()) for k in LIMIT_KEYS}
