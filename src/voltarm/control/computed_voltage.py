"""Baseline: model-based computed voltage.

Computed torque on the controller's nominal rigid-body and rotor model, mapped through its nominal
motor model to a voltage (exact when the model is exact):

    qdd_ref = J^+ (A_d + kd ed + kp e - Jdot qd)
    tau     = D(q) qdd_ref + C(q, qd) qd + G(q)                       (eq. 1)
    I_ref   = (J_m qdd_ref / r + B qd / r + r tau) / Km                (eqs. 2-3, 5)
    v       = R I_ref + L (I_ref - I_ref,prev) / T + Kb qd / r         (eq. 4)

(``I_ref,prev = I_ref`` at the first tick). The law's one implementation is
:func:`voltarm.kernels.laws.computed_voltage_tick` (inverse dynamics by
:func:`voltarm.kernels.dynamics.rnea`); :meth:`ComputedVoltageController.law` is the numpy path
for joints the kernels do not know.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import TaskController, inverse
from voltarm.errors import ConfigError
from voltarm.kernels import laws

FloatArray = np.ndarray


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

    def _motor_arrays(self) -> tuple[FloatArray, ...]:
        """``J/r, B/r, r, Km, R, L, Kb/r`` of the nominal motors and ``(warm, i_prev)``."""
        if not hasattr(self, "_motor"):
            m = self.motors
            r = np.asarray(m.r, dtype=float)
            values = (np.asarray(m.J) / r, np.asarray(m.B) / r, r, m.Km, m.R, m.L,
                      np.asarray(m.Kb) / r)  # fmt: skip
            self._motor = tuple(np.array(a, dtype=float) for a in values)
            self._cv_state = (np.zeros(1), np.zeros(self.robot.nv))
        return self._motor

    def _kernel(self) -> tuple[laws.ComputedVoltageParams, laws.ComputedVoltageState]:
        if self.task.kind != "position":
            raise ConfigError("controller.type computed_voltage supports position tasks only")
        p = self.params
        prm = laws.ComputedVoltageParams(self._law(), float(p.kp), float(p.kd),
                                         *self._motor_arrays())  # fmt: skip
        return prm, laws.ComputedVoltageState(self._task_state, *self._cv_state)

    def reset(self) -> None:
        """Forget the previous task velocity and current reference."""
        super().reset()
        if self.task.kind != "position":
            raise ConfigError("controller.type computed_voltage supports position tasks only")
        self._motor_arrays()
        warm, i_prev = self._cv_state
        warm[0] = 0.0
        i_prev[:] = 0.0

    def law(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, J: FloatArray,
        e: FloatArray, ed: FloatArray, a_ref: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """See the module docstring."""
        p = self.params
        robot = self.robot
        bias = robot.task_bias_acceleration(q, qd)[self.task.rows]
        qdd_ref = inverse(J, a_ref + p.kd * ed + p.kp * e - bias, p.damping)
        tau = robot.mass_matrix(q) @ qdd_ref + robot.coriolis(q, qd) + robot.gravity(q)
        j_r, b_r, r, km, res, ind, kb_r = self._motor_arrays()
        warm, i_prev = self._cv_state
        current = (j_r * qdd_ref + b_r * qd + r * tau) / km
        di = (current - i_prev) / self.T if warm[0] > 0.5 else 0.0
        i_prev[:] = current
        warm[0] = 1.0
        return res * current + ind * di + kb_r * qd
