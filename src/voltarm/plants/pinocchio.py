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
        """State derivative ``xdot = [qd, qdd, dI/dt, ...]``, the rates of every block of x
        (:meth:`ElectricArm.derivative`)."""
        return self.derivative_for_input(np.asarray(x, dtype=float), v - phi)

    def derivative_for_input(self, x: FloatArray, u: FloatArray, h_mean: float = 0.0) -> (
        FloatArray
    ):  # fmt: skip
        """``xdot`` for the circuit input ``u = v - phi``: the drive's torque, one ABA with the
        rotors as armature, and the circuit's ``dI/dt``; with the winding temperatures their
        rate, with the bristle deflections theirs (0 and the LuGre torque averaged over a step
        of ``h_mean > 0``, as the kernels' :func:`~voltarm.kernels.plant.
        electric_derivative_into`). A ``3 n`` state has ``R`` and no LuGre, as the kernels'."""
        n = self.n
        qd = x[n : 2 * n]
        current = x[2 * n : 3 * n]
        electric = self.electric
        temp, housing, z = (electric.block(x, b) for b in ("T", "Th", "z"))
        tau = electric.joint_torque(qd, current, x[:n], z, h_mean)
        parts = [qd, pin.aba(self._model, self._data, x[:n], qd, tau),
                 electric.current_rate(u, qd, current, temp)]  # fmt: skip
        if temp is not None:
            parts.append(electric.temperature_rate(current, temp, housing))
        if housing is not None:
            assert temp is not None and electric.thermal is not None
            parts.append(electric.thermal.housing_rate(temp, housing))
        if z is not None:
            assert electric.lugre is not None and electric.gear is not None
            parts.append(
                np.zeros(n) if h_mean > 0.0 else electric.lugre.rate(z, qd / electric.gear)
            )
        return np.concatenate(parts)

    def _rk4(self, x: FloatArray, u: FloatArray, h: float, substeps: int) -> FloatArray:
        half = 0.5 * h
        sixth = h / 6.0
        f = self.derivative_for_input
        e = self.electric
        n = self.n
        lugre = None if self.bristle(x) is None else e.lugre
        for _ in range(substeps):
            k1 = f(x, u, h)
            k2 = f(x + half * k1, u, h)
            k3 = f(x + half * k2, u, h)
            k4 = f(x + h * k3, u, h)
            x = x + sixth * (k1 + 2.0 * (k2 + k3) + k4)
            if lugre is not None:  # the bristles, at the step's mean motor speed (its dq / h)
                assert e.gear is not None
                w = (k1[:n] + 2.0 * (k2[:n] + k3[:n]) + k4[:n]) / 6.0 / e.gear
                x[-n:] = lugre.advance(x[-n:], w, h)
            if e.limits is not None:  # the current limit holds step by step, as the kernels'
                x[2 * n : 3 * n] = np.clip(x[2 * n : 3 * n], -e.limits.current, e.limits.current)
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
