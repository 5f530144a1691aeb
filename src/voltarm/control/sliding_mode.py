"""Baseline: discrete sliding-mode voltage control with an uncertainty bound (the approach the
paper contrasts itself with).

With the task-space sliding variable ``sigma = ed + lam e`` and its joint-space image
``s = Jh^-1 sigma``:

    v = Jh^-1 (A_d + lam ed) + K sat(s / phi)

``K`` [V] is the uncertainty bound; ``phi`` the boundary layer (0: the discontinuous ``sign``,
whose chattering then shows in the voltages); ``A_d = edd + A`` as measured.

The law's one implementation is :func:`voltarm.kernels.laws.sliding_mode_law` (position and
pose tasks); both loops call it.
"""

from __future__ import annotations

from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import FloatArray, TaskController
from voltarm.kernels import laws


class SlidingModeParams(ControllerParams):
    """Surface slope ``lam`` [1/s], bound ``K`` [V], boundary layer ``phi`` [rad/s]."""

    lam: PositiveFloat = 50.0
    bound: PositiveFloat = 10.0
    boundary: float = Field(default=0.02, ge=0.0)
    jacobian_scale: PositiveFloat = 1.0
    damping: float = Field(default=0.0, ge=0.0)


@register("sliding_mode", SlidingModeParams)
class SlidingModeController(TaskController):
    """Discrete sliding-mode voltage control with an uncertainty bound and a boundary layer."""

    params: SlidingModeParams
    extra = "s"

    def _kernel(self) -> tuple[laws.SlidingModeParams, laws.TaskState]:
        p = self.params
        prm = laws.SlidingModeParams(self._law(), float(p.lam), float(p.bound), float(p.boundary))
        return prm, self._task_state

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray
    ) -> None:
        laws.sliding_mode_law(0, J, A, self._kernel_params, self._log1)
