"""Baseline: model-based computed voltage.

Computed torque on the controller's nominal rigid-body and rotor model, mapped through its nominal
motor model to a voltage (exact when the model is exact):

    qdd_ref = J^+ (A_d + kd ed + kp e - Jdot qd)
    tau     = D(q) qdd_ref + C(q, qd) qd + G(q)                       (eq. 1)
    I_ref   = (J_m qdd_ref / r + B qd / r + r tau) / Km                (eqs. 2-3, 5)
    v       = R I_ref + L (I_ref - I_ref,prev) / T + Kb qd / r         (eq. 4)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import TaskController, inverse
from voltarm.errors import ConfigError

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
        if self.task.kind != "position":
            raise ConfigError("controller.type computed_voltage supports position tasks only")
        m = self.motors
        self._Jr, self._Br, self._r = m.J / m.r, m.B / m.r, np.array(m.r)
        self._R, self._L, self._Kb_r, self._Km = np.array(m.R), np.array(m.L), m.Kb / m.r, m.Km
        self.reset()

    def reset(self) -> None:
        """Forget the previous task velocity and current reference."""
        super().reset()
        self._i_prev: FloatArray | None = None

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
        current = (self._Jr * qdd_ref + self._Br * qd + self._r * tau) / self._Km
        di = 0.0 if self._i_prev is None else (current - self._i_prev) / self.T
        self._i_prev = current
        return self._R * current + self._L * di + self._Kb_r * qd
