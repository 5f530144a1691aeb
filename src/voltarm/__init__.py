"""voltarm: simulation and control of electrically driven robot manipulators.

The inputs are motor voltages; every joint is driven by a geared permanent-magnet DC motor.

    from voltarm import Robot, MotorBank, ElectricArm

The names are imported on first use (PEP 562), so that ``voltarm --help`` and the modules that
need none of them (``voltarm.errors``) do not pay for Pinocchio, numba and the URDF parser.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from voltarm.errors import VoltarmError

if TYPE_CHECKING:
    from voltarm.actuators import MotorBank
    from voltarm.plants import ElectricArm
    from voltarm.robot import Robot

__version__ = "0.1.0"

__all__ = ["ElectricArm", "MotorBank", "Robot", "VoltarmError", "__version__"]

_LAZY = {
    "MotorBank": "voltarm.actuators",
    "ElectricArm": "voltarm.plants",
    "Robot": "voltarm.robot",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'voltarm' has no attribute {name!r}")
