"""Plants: the electrically driven arm behind the :class:`Plant` protocol.

- :mod:`.protocol`: :class:`Plant` (what the loop needs), :class:`CompiledPlant` (what the
  compiled loop needs), :class:`FixedStepPlant` (a plant built for one step),
  :class:`PlantDescription` (what the record says);
- :mod:`.electric`: :class:`ElectricModel`, the one description of the motors, amplifier,
  friction and limits;
- :mod:`.backend`: :func:`choose_backend`, the compiled kernels or Pinocchio;
- :mod:`.arm`: :class:`ElectricArm`, the shared part, and :func:`electric_arm`, the factory
  (``ElectricArm(...)`` calls it);
- :mod:`.pinocchio`: :class:`PinocchioArm`, the reference; :mod:`.compiled`: :class:`CompiledArm`.
"""

from voltarm.plants.arm import ElectricArm, electric_arm
from voltarm.plants.backend import BACKENDS, choose_backend
from voltarm.plants.compiled import CompiledArm
from voltarm.plants.electric import FRICTION_EPS, LIMIT_TOLERANCE, ElectricModel
from voltarm.plants.pinocchio import PinocchioArm
from voltarm.plants.protocol import CompiledPlant, FixedStepPlant, Plant, PlantDescription

__all__ = [
    "BACKENDS",
    "FRICTION_EPS",
    "LIMIT_TOLERANCE",
    "CompiledArm",
    "CompiledPlant",
    "ElectricArm",
    "ElectricModel",
    "FixedStepPlant",
    "PinocchioArm",
    "Plant",
    "PlantDescription",
    "choose_backend",
    "electric_arm",
]
