"""What the simulation loop needs of a plant: the :class:`Plant` protocol.

A plant holds the state ``x = [q, qd, I]`` of n joints driven by n motors and advances it over
one sampling period with the voltage held (zero-order hold). Three implementations:

- :class:`voltarm.plants.PinocchioArm`: the reference, one ``pinocchio.aba`` per derivative;
- :class:`voltarm.plants.CompiledArm`: the same model in the numba kernels, and the only plant
  the compiled closed loop (:func:`voltarm.kernels.loop.closed_loop`) can run, through
  :class:`CompiledPlant`;
- ``bench/mujoco_plant.py``'s ``MujocoArm``: MuJoCo's ``dcmotor`` (benchmarks).

:func:`voltarm.sim.simulate` uses nothing else of a plant.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

FloatArray = np.ndarray


@dataclass(frozen=True)
class PlantDescription:
    """What the record says about the plant (``SimResult.meta``).

    Attributes:
        robot: The robot's name. end_effector: Its task frame.
        joint_names: The driven joints, in state order.
        backend: ``"compiled"``, ``"pinocchio"``, or another plant's own name (``"mujoco"``).
        backend_reason: Why this backend (empty when it is the one asked for, or the default).
        v_max: Amplifier limits [V].
        drive: The drive's limits and the windings' ambient, for the summary (``Km`` [N m/A];
            ``torque`` [N m], ``current`` [A], ``current_rate`` [A/s] where limited;
            ``ambient`` [°C] with the thermal model); None without either.
    """

    robot: str
    end_effector: str
    joint_names: tuple[str, ...]
    backend: str
    backend_reason: str
    v_max: tuple[float, ...]
    drive: dict[str, Any] | None = None

    def meta(self) -> dict[str, Any]:
        """The record's metadata entries."""
        out: dict[str, Any] = {
            "robot": self.robot,
            "joint_names": list(self.joint_names),
            "end_effector": self.end_effector,
            "v_max": list(self.v_max),
            "plant_backend": self.backend,
        }
        if self.backend_reason:
            out["plant_backend_reason"] = self.backend_reason
        if self.drive is not None:
            out["drive"] = self.drive
        return out


@runtime_checkable
class Plant(Protocol):
    """An electrically driven arm as the simulation loop sees it.

    State layout: ``x = [q, qd, I]``, ``3 n`` floats: joint positions [rad or m], velocities
    [rad/s or m/s] and motor currents [A], in the order of ``description.joint_names``; then,
    as :attr:`state_blocks` names them, n winding temperatures ``T`` [°C], n housing
    temperatures ``Th`` [°C] (two thermal nodes) and n bristle deflections ``z`` [rad] (LuGre
    friction) when the motors have them.
    """

    #: Number of driven joints (and motors).
    n: int

    @property
    def state_size(self) -> int:
        """Length of the state, ``3 n`` and n more per block after ``I``."""
        ...

    @property
    def state_blocks(self) -> tuple[str, ...]:
        """The state's blocks of n, in order: ``("q", "qd", "I")``, then ``"T"``, ``"Th"`` and
        ``"z"`` when the state has them."""
        ...

    @property
    def description(self) -> PlantDescription:
        """The frozen description for the record."""
        ...

    def split(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Views ``(q, qd, I)`` of a state."""
        ...

    def initial_state(
        self,
        q: Sequence[float] | FloatArray,
        qd: Sequence[float] | FloatArray | None = None,
        current: Sequence[float] | FloatArray | None = None,
    ) -> FloatArray:
        """Stack ``[q, qd, I]`` (zeros where not given) and check it (:meth:`check_state`)."""
        ...

    def check_state(self, x: FloatArray) -> FloatArray:
        """x as a float array of length ``3 n`` with finite entries.

        Raises:
            StateError: On a wrong shape or a non-finite entry (named by :meth:`describe_state`).
        """
        ...

    def describe_state(self, idx: Any) -> str:
        """Name the state entries ``idx`` for a message, e.g. ``"qd[joint2], I[joint3]"``."""
        ...

    def limit_violation(self, q: FloatArray, check_limits: bool = True) -> int | None:
        """The index of the first joint outside its position limits (by more than the limit
        tolerance), or None (always None when ``check_limits`` is false)."""
        ...

    def joint_limits(self, j: int) -> tuple[float, float]:
        """Position limits ``(lower, upper)`` of joint j [rad or m]."""
        ...

    def amplifier(self, v: FloatArray) -> FloatArray:
        """The amplifier: commanded voltage -> the voltage applied at the motor terminals."""
        ...

    def advance(
        self,
        x: FloatArray,
        v: FloatArray,
        phi: FloatArray,
        dt: float,
        substeps: int,
        check_limits: bool = True,
    ) -> tuple[FloatArray, int]:
        """One sampling period from x: the amplifier applies ``v`` (commanded voltage [V],
        held), the circuits see it minus ``phi`` (disturbance voltage [V], held), ``substeps``
        integration steps of ``dt / substeps``; then the state is checked.

        Returns:
            The new state (a new array) and a :class:`voltarm.status.Status`: ``OK``,
            ``NON_FINITE_STATE`` or ``JOINT_LIMIT``. It raises nothing: the loop turns the
            status into an exception with the run's context (:func:`voltarm.sim.stops.
            stop_error`).
        """
        ...


@runtime_checkable
class CompiledPlant(Plant, Protocol):
    """A plant the compiled closed loop can run: it hands its model to the kernels."""

    def compiled_plant(
        self, sampling_period: float, substeps: int, check_limits: bool, sigma_limit: float
    ) -> Any:
        """The :class:`voltarm.kernels.loop.PlantKernel` of one run."""
        ...


@runtime_checkable
class FixedStepPlant(Plant, Protocol):
    """A plant whose integration step is part of its model, fixed when it is built (MuJoCo's
    ``timestep``, ``bench/mujoco_plant.py``): the loop must run at its sampling period and
    substeps, or :func:`voltarm.sim.simulate` refuses it."""

    #: The sampling period it was built for [s].
    sampling_period: float
    #: Its steps per sampling period.
    substeps: int
