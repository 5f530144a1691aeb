"""The reference plant: the electric model with one ``pinocchio.aba`` call per derivative.

It runs any model Pinocchio can (a helical joint, say), from Python; the compiled plant is
checked against it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from voltarm.plants.arm import ElectricArm
from voltarm.status import Status

FloatArray = np.ndarray


class PinocchioArm(ElectricArm, backend="pinocchio"):
    """The electric arm with Pinocchio's articulated-body algorithm, RK4 in numpy."""

    def derivative(self, x: FloatArray, v: FloatArray, phi: FloatArray) -> FloatArray:
        """State derivative ``xdot = [qd, qdd, dI/dt]`` (:meth:`ElectricArm.derivative`)."""
        return self.derivative_for_input(np.asarray(x, dtype=float), v - phi)

    def derivative_for_input(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """``xdot`` for the circuit input ``u = v - phi``: the drive's torque, one ABA with the
        rotors as armature, and the circuit's ``dI/dt``."""
        n = self.n
        qd = x[n : 2 * n]
        current = x[2 * n : 3 * n]
        electric = self.electric
        qdd = pin.aba(self._model, self._data, x[:n], qd, electric.joint_torque(qd, current, x[:n]))
        if electric.thermal is None or x.shape[0] == 3 * n:  # a 3 n state: R, as the kernels
            return np.concatenate((qd, qdd, electric.current_rate(u, qd, current)))
        temp = x[3 * n :]
        return np.concatenate((qd, qdd, electric.current_rate(u, qd, current, temp),
                               electric.temperature_rate(current, temp)))  # fmt: skip

    def _rk4(self, x: FloatArray, u: FloatArray, h: float, substeps: int) -> FloatArray:
        half = 0.5 * h
        sixth = h / 6.0
        f = self.derivative_for_input
        limits = self.electric.limits
        for _ in range(substeps):
            k1 = f(x, u)
            k2 = f(x + half * k1, u)
            k3 = f(x + half * k2, u)
            k4 = f(x + h * k3, u)
            x = x + sixth * (k1 + 2.0 * (k2 + k3) + k4)
            if limits is not None:  # the current limit holds step by step, as the kernels'
                n = self.n
                x[2 * n : 3 * n] = np.clip(x[2 * n : 3 * n], -limits.current, limits.current)
        return x

    def advance(
        self,
        x: FloatArray,
        v: FloatArray,
        phi: FloatArray,
        dt: float,
        substeps: int,
        check_limits: bool = True,
    ) -> tuple[FloatArray, int]:
        """One sampling period (:meth:`voltarm.plants.Plant.advance`): amplifier, RK4, checks."""
        x_new = self._rk4(np.asarray(x, dtype=float), self.amplifier(v) - phi, dt / substeps,
                          substeps)  # fmt: skip
        if not np.isfinite(x_new).all():
            return x_new, Status.NON_FINITE_STATE
        if self.limit_violation(x_new[: self.n], check_limits) is not None:
            return x_new, Status.JOINT_LIMIT
        if self.overheated(x_new):
            return x_new, Status.OVERHEATED
        return x_new, Status.OK
