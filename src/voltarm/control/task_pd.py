"""Baseline: the paper's task-space voltage law without the estimator,
``v = Jh^-1 (A_d + kd ed + kp e)`` (eq. 16 with f = 0)."""

from __future__ import annotations

import numpy as np
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import TaskController, inverse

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

    def law(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, J: FloatArray,
        e: FloatArray, ed: FloatArray, a_ref: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """``v = Jh^-1 (A_d + kd ed + kp e)``."""
        p = self.params
        return inverse(p.jacobian_scale * J, a_ref + p.kd * ed + p.kp * e, p.damping)
