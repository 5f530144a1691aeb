"""The compiled plant: the electric model in the numba kernels of :mod:`voltarm.kernels.rigid_body`.

The same algorithm as Pinocchio's ``aba`` (the tests compare them on every arm they use), the
same :class:`~voltarm.plants.electric.ElectricModel` (handed over as
:meth:`~voltarm.plants.electric.ElectricModel.drive`), without Python inside a sampling period.
It is the plant the compiled closed loop runs (:meth:`CompiledArm.compiled_plant`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from voltarm.actuators import MotorBank
from voltarm.compile_ahead import wait_for
from voltarm.kernels.lumped import NO_FRAME, plant_rows
from voltarm.kernels.plant import Drive, advance_period, rk4
from voltarm.kernels.rigid_body import new_workspace
from voltarm.kernels.tree import KinematicTree, Tree
from voltarm.plants.arm import ElectricArm
from voltarm.robot import Robot

FloatArray = np.ndarray
#: Where ``plant_rows``' output rows stand in its arguments (after x, u, the tree, the drive and
#: the workspace).
_ROWS_OUT = 5


class CompiledArm(ElectricArm, backend="compiled"):
    """The electric arm in compiled kernels (revolute and prismatic joints, aligned or not).

    Attributes:
        tree: The kernels' rigid-body model (with the rotors as armature).
        drive: The kernels' copy of the electric model's coefficients.

    Raises:
        BackendError: If the kernels do not cover a joint (naming it).
    """

    def __init__(
        self,
        robot: Robot,
        motors: MotorBank,
        backend: str | None = None,
        rigid_body: pin.Model | None = None,
        viscous: float | FloatArray = 0.0,
        coulomb: float | FloatArray = 0.0,
    ) -> None:
        super().__init__(robot, motors, backend, rigid_body, viscous, coulomb)
        self.tree: Tree = KinematicTree.from_pinocchio(self._model).kernel()
        self.drive: Drive = self.electric.drive()
        # the Python entry points take plain tuples (numba types a named tuple slowly)
        self._tuples = (tuple(self.tree), tuple(self.drive))
        self._v_max = np.array(self.electric.v_max)
        self._lower = np.array(self.electric.lower)
        self._upper = np.array(self.electric.upper)
        self._no_lower = np.full(self.n, -np.inf)
        self._no_upper = np.full(self.n, np.inf)
        self._no_motion = (np.empty((0, 6)), np.empty((0, 6, self.n)))  # plant_rows' acc, jac

    @property
    def kernel_model(self) -> tuple[Tree, Drive]:
        """``(tree, drive)``, the model the kernels take."""
        return self.tree, self.drive

    def derivative(self, x: FloatArray, v: FloatArray, phi: FloatArray) -> FloatArray:
        """State derivative ``xdot = [qd, qdd, dI/dt, ...]``, the rates of every block of x
        (:meth:`ElectricArm.derivative`), by the kernel that also serves the record's ``psi``
        (one compilation for both)."""
        args = self._rows_args(x, v - phi)
        wait_for(plant_rows)
        plant_rows(*args)
        return args[_ROWS_OUT][0]

    def rows_job(self) -> tuple[Any, tuple[Any, ...]]:
        """``plant_rows`` and arguments of the types :meth:`derivative` and the record's
        ``psi`` call it with (one compilation): for compiling it ahead
        (:mod:`voltarm.compile_ahead`)."""
        return plant_rows, self._rows_args(np.zeros(self.state_size), np.zeros(self.n))

    def _rows_args(self, x: FloatArray, u: FloatArray) -> tuple[Any, ...]:
        """``plant_rows``' arguments for one state x and circuit input u, no frame wanted."""
        x = np.array(x, dtype=float, ndmin=2)
        return (x, np.array(u, dtype=float, ndmin=2), *self._tuples,
                tuple(new_workspace(self.n)), np.empty_like(x), NO_FRAME,
                *self._no_motion)  # fmt: skip

    def _rk4(self, x: FloatArray, u: FloatArray, h: float, substeps: int) -> FloatArray:
        return rk4(x, np.asarray(u, dtype=float), h, substeps, *self._tuples)

    def advance(
        self,
        x: FloatArray,
        v: FloatArray,
        phi: FloatArray,
        dt: float,
        substeps: int,
        check_limits: bool = True,
    ) -> tuple[FloatArray, int]:
        """One sampling period (:meth:`voltarm.plants.Plant.advance`) in one compiled call."""
        lo = self._lower if check_limits else self._no_lower
        hi = self._upper if check_limits else self._no_upper
        x_new, status = advance_period(
            np.asarray(x, dtype=float), np.asarray(v, dtype=float), np.asarray(phi, dtype=float),
            self._v_max, lo, hi, dt / substeps, substeps, *self._tuples,
        )  # fmt: skip
        return x_new, int(status)

    def compiled_plant(
        self, sampling_period: float, substeps: int, check_limits: bool, sigma_limit: float
    ) -> Any:
        """The :class:`voltarm.kernels.loop.PlantKernel` of one run of the compiled loop."""
        from voltarm.kernels.loop import PlantKernel

        lo = self._lower if check_limits else self._no_lower
        hi = self._upper if check_limits else self._no_upper
        return PlantKernel(
            self.tree, self.drive, self._v_max.copy(), lo.copy(), hi.copy(),
            sampling_period / substeps, substeps, float(sigma_limit),
        )  # fmt: skip
