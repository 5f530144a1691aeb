"""voltarm: simulation and control of electrically driven robot manipulators.

The inputs are motor voltages; every joint is driven by a geared permanent-magnet DC motor.

    from voltarm import Robot, MotorBank, ElectricArm
"""

from voltarm.actuators import MotorBank
from voltarm.errors import VoltarmError
from voltarm.plant import ElectricArm
from voltarm.robot import Robot

__version__ = "0.1.0"

__all__ = ["ElectricArm", "MotorBank", "Robot", "VoltarmError", "__version__"]
