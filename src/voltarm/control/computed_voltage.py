"""Baseline: model-based computed voltage.

Computed torque on the controller's nominal rigid-body and rotor model, mapped through its nominal
motor model to a voltage (exact when the model is exact):

    qdd_ref = J^+ (A_d + kd ed + kp e - Jdot qd)
    tau     = D(q) qdd_ref + C(q, qd) qd + G(q)                       (eq. 1)
    I_ref   = (J_m qdd_ref / r + B qd / r + r tau) / Km                (eqs. 2-3, 5)
    v       = R I_ref + L (I_ref - I_ref,prev) / T + Kb qd / r         (eq. 4)

(``A_d = edd + A`` as measured; ``I_ref,prev = I_ref`` at the first tick). The law's one
implementation is :func:`voltarm.kernels.laws.computed_voltage_reference` and
:func:`~voltarm.kernels.laws.computed_voltage_law`; ``Jdot qd`` and ``tau`` come from the
kernels (:mod:`voltarm.kernels.dynamics`) in the compiled tick, from Pinocchio otherwise.
Position tasks only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import FloatArray, TaskController
from voltarm.errors import ConfigError
from voltarm.kernels import laws


class ComputedVoltageParams(ControllerParams):
    """Task-space gains [1/s^2, 1/s] (higher than the paper's: a model-based law can afford the
    bandwidth) and the inverse's damping [m/rad]."""

    kp: PositiveFloat = 2500.0
    kd: PositiveFloat = 100.0
    damping: float = Field(default=0.0, ge=0.0)


@register("computed_voltage", ComputedVoltageParams)
class ComputedVoltageController(TaskController):
    """Computed torque on the nominal model, through the nominal motor model to voltages."""

    params: ComputedVoltageParams

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.reset()

    def _kernel(self) -> tuple[laws.ComputedVoltageParams, laws.ComputedVoltageState]:
        if self.task.kind != "position":
            raise ConfigError("controller.type computed_voltage supports position tasks only")
        p, m = self.params, self.motors
        r = np.asarray(m.r, dtype=float)
        motor = (np.asarray(m.J) / r, np.asarray(m.B) / r, r, m.Km, m.R, m.L,
                 np.asarray(m.Kb) / r)  # fmt: skip
        prm = laws.ComputedVoltageParams(self._law(), float(p.kp), float(p.kd),
                                         *(np.array(a, dtype=float) for a in motor))  # fmt: skip
        state = laws.ComputedVoltageState(self._task_state, np.zeros(1), np.zeros(self.n))
        return prm, state

    def reset(self) -> None:
        """Forget the previous task velocity and current reference."""
        super().reset()
        self._kernel_state.warm[0] = 0.0
        self._kernel_state.i_prev[:] = 0.0

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray
    ) -> None:
        robot, n, prm = self.robot, self.n, self._kernel_params
        q, qd = x[:n].copy(), x[n:].copy()
        bias = robot.task_bias_acceleration(q, qd)
        qdd = laws.computed_voltage_reference(0, J, A, bias, prm, self._log1)
        tau = robot.mass_matrix(q) @ qdd + robot.coriolis(q, qd) + robot.gravity(q)
        laws.computed_voltage_law(0, x, qdd, tau, prm, self._kernel_state, self._log1)
