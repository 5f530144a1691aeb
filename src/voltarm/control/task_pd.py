"""Baseline: the paper's task-space voltage law without the estimator,
``v = Jh^-1 (A_d + kd ed + kp e)`` (eq. 16 with f = 0), with ``A_d = edd + A`` as measured.

The law's one implementation is :func:`voltarm.kernels.laws.task_pd_tick` (position and pose
tasks); :meth:`TaskPDController.law` is the numpy path for joints the kernels do not know."""

from __future__ import annotations

import numpy as np
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import TaskController, inverse
from voltarm.kernels import laws

FloatArray = np.ndarray


class TaskPDParams(ControllerParams):
    """Gains [1/s^2, 1/s], the controller's Jacobian scale and the inverse's damping [m/rad]."""

    kp: PositiveFloat = 388.0
    kd: PositiveFloat = 108.0
    jacobian_scale: PositiveFloat = 1.0
    damping: float = Field(default=0.0, ge=0.0)


@register("task_pd", TaskPDParams)
class TaskPDController(TaskController):
    """Task-space PD voltage law (the paper's law without its fuzzy estimator)."""

    params: TaskPDParams

    def _kernel(self) -> tuple[laws.TaskPDParams, laws.TaskState]:
        p = self.params
        return laws.TaskPDParams(self._law(), float(p.kp), float(p.kd)), self._task_state

    def law(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, J: FloatArray,
        e: FloatArray, ed: FloatArray, a_ref: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """``v = Jh^-1 (A_d + kd ed + kp e)``."""
        p = self.params
        return inverse(p.jacobian_scale * J, a_ref + p.kd * ed + p.kp * e, p.damping)
