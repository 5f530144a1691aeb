"""Baseline: the paper's task-space voltage law without the estimator,
``v = Jh^-1 (A_d + kd ed + kp e)`` (eq. 16 with f = 0), with ``A_d = edd + A`` as measured
(``A`` the backward-difference task acceleration, 0 at the first tick).

The law's one implementation is :func:`task_pd_law` (position and pose tasks); the compiled tick
:func:`task_pd_tick` measures the task first, and both loops call it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import FloatArray, TaskController, TaskLog, TaskState, measure_into
from voltarm.kernels.dispatch import register_tick
from voltarm.kernels.jit import inner
from voltarm.kernels.task import TaskLaw, inverse_apply, scaled
from voltarm.kernels.tree import Tree


class TaskPDParams(ControllerParams):
    """Gains [1/s^2, 1/s], the controller's Jacobian scale and the inverse's damping [m/rad]."""

    kp: PositiveFloat = 388.0
    kd: PositiveFloat = 108.0
    jacobian_scale: PositiveFloat = 1.0
    damping: float = Field(default=0.0, ge=0.0)


class TaskPDKernelParams(NamedTuple):
    """``kp`` [1/s^2], ``kd`` [1/s] and the task/inverse of the law."""

    law: TaskLaw
    kp: float
    kd: float


@njit(cache=True, error_model="numpy")
def task_pd_law(
    k: int, J: np.ndarray, A: np.ndarray, prm: TaskPDKernelParams, log: TaskLog
) -> None:  # pragma: no cover - compiled
    """``v = Jh^-1 (a_ref + kd ed + kp e)``, ``a_ref = edd + A``, from row k's errors."""
    m = A.shape[0]
    e, ed, edd = log.e[k], log.ed[k], log.edd[k]
    rhs = np.empty((m, 1))
    for i in range(m):
        rhs[i, 0] = (edd[i] + A[i]) + prm.kd * ed[i] + prm.kp * e[i]
    sol = inverse_apply(scaled(J, prm.law.scale), rhs, prm.law.exact, prm.law.damping)
    for i in range(sol.shape[0]):
        log.v_cmd[k, i] = sol[i, 0]


@inner
def task_pd_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: TaskPDKernelParams, st: TaskState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task measurement, then :func:`task_pd_law`."""
    J, A, _ = measure_into(k, x, X_d, V_d, A_d, tree, prm.law, st, log)
    task_pd_law(k, J, A, prm, log)


register_tick(TaskPDKernelParams, task_pd_tick)


@register("task_pd", TaskPDParams)
class TaskPDController(TaskController):
    """Task-space PD voltage law (the paper's law without its fuzzy estimator)."""

    params: TaskPDParams

    def _kernel(self) -> tuple[TaskPDKernelParams, TaskState]:
        p = self.params
        return TaskPDKernelParams(self._law(), float(p.kp), float(p.kd)), self._task_state

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> None:  # fmt: skip
        task_pd_law(0, J, A, self._kernel_params, self._log1)
