"""The electrically driven arm: kept for ``from voltarm.plant import ElectricArm``.

The plants live in :mod:`voltarm.plants` (the :class:`~voltarm.plants.Plant` protocol, the
Pinocchio and compiled implementations, the electric model).
"""

from voltarm.plants import CompiledArm, ElectricArm, ElectricModel, PinocchioArm, Plant

__all__ = ["CompiledArm", "ElectricArm", "ElectricModel", "PinocchioArm", "Plant"]
