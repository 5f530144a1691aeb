"""Baseline: discrete sliding-mode voltage control with an uncertainty bound (the approach the
paper contrasts itself with).

With the task-space sliding variable ``sigma = ed + lam e`` and its joint-space image
``s = Jh^-1 sigma``:

    v = Jh^-1 (A_d + lam ed) + K sat(s / phi)

``K`` [V] is the uncertainty bound; ``phi`` the boundary layer (0: the discontinuous ``sign``,
whose chattering then shows in the voltages); ``A_d = edd + A`` as measured.

The law's one implementation is :func:`sliding_mode_law` (position and pose tasks); the
compiled tick :func:`sliding_mode_tick` measures the task first, and both loops call it.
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


class SlidingModeParams(ControllerParams):
    """Surface slope ``lam`` [1/s], bound ``K`` [V], boundary layer ``phi`` [rad/s]."""

    lam: PositiveFloat = 50.0
    bound: PositiveFloat = 10.0
    boundary: float = Field(default=0.02, ge=0.0)
    jacobian_scale: PositiveFloat = 1.0
    damping: float = Field(default=0.0, ge=0.0)


class SlidingModeKernelParams(NamedTuple):
    """Surface slope ``lam`` [1/s], bound ``K`` [V], boundary layer ``phi`` (0: sign)."""

    law: TaskLaw
    lam: float
    bound: float
    boundary: float


@njit(cache=True, error_model="numpy")
def sliding_mode_law(
    k: int, J: np.ndarray, A: np.ndarray, prm: SlidingModeKernelParams, log: TaskLog
) -> None:  # pragma: no cover - compiled
    """``s = Jh^-1 (ed + lam e)``, ``v = Jh^-1 (a_ref + lam ed) + K sat(s / phi)`` (``sign``
    for phi = 0), from row k's errors; s goes to ``log.extra``."""
    m = A.shape[0]
    e, ed, edd = log.e[k], log.ed[k], log.edd[k]
    rhs = np.empty((m, 2))
    for i in range(m):
        rhs[i, 0] = (edd[i] + A[i]) + prm.lam * ed[i]
        rhs[i, 1] = ed[i] + prm.lam * e[i]
    sol = inverse_apply(scaled(J, prm.law.scale), rhs, prm.law.exact, prm.law.damping)
    for i in range(sol.shape[0]):
        s = sol[i, 1]
        log.extra[k, i] = s
        sw = np.sign(s) if prm.boundary == 0.0 else min(max(s / prm.boundary, -1.0), 1.0)
        log.v_cmd[k, i] = sol[i, 0] + prm.bound * sw


@inner
def sliding_mode_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: SlidingModeKernelParams, st: TaskState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task measurement, then :func:`sliding_mode_law`."""
    J, A, _ = measure_into(k, x, X_d, V_d, A_d, tree, prm.law, st, log)
    sliding_mode_law(k, J, A, prm, log)


register_tick(SlidingModeKernelParams, sliding_mode_tick)


@register("sliding_mode", SlidingModeParams)
class SlidingModeController(TaskController):
    """Discrete sliding-mode voltage control with an uncertainty bound and a boundary layer."""

    params: SlidingModeParams
    extra = "s"

    def _kernel(self) -> tuple[SlidingModeKernelParams, TaskState]:
        p = self.params
        prm = SlidingModeKernelParams(self._law(), float(p.lam), float(p.bound),
                                      float(p.boundary))  # fmt: skip
        return prm, self._task_state

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> None:  # fmt: skip
        sliding_mode_law(0, J, A, self._kernel_params, self._log1)
