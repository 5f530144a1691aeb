"""Baseline: the paper's task-space voltage law without the estimator,
``v = Jh^-1 (A_d + kd ed + kp e)`` (eq. 16 with f = 0), with ``A_d = edd + A`` as measured
(``A`` the backward-difference task acceleration, 0 at the first tick).

The law's one implementation is :func:`voltarm.kernels.laws.task_pd_law` (position and pose
tasks); both loops call it."""

from __future__ import annotations

from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import FloatArray, TaskController
from voltarm.kernels import laws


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

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray
    ) -> None:
        laws.task_pd_law(0, J, A, self._kernel_params, self._log1)
