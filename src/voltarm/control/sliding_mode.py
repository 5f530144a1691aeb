"""Baseline: discrete sliding-mode voltage control with an uncertainty bound (the approach the
paper contrasts itself with).

With the task-space sliding variable ``sigma = ed + lam e`` and its joint-space image
``s = Jh^-1 sigma``:

    v = Jh^-1 (A_d + lam ed) + K sat(s / phi)

``K`` [V] is the uncertainty bound; ``phi`` the boundary layer (0: the discontinuous ``sign``,
whose chattering then shows in the voltages).

The law's one implementation is :func:`voltarm.kernels.laws.sliding_mode_tick` (position and
pose tasks); :meth:`SlidingModeController.law` is the numpy path for joints the kernels do not
know.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import TaskController, inverse
from voltarm.kernels import laws

FloatArray = np.ndarray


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

    def law(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, J: FloatArray,
        e: FloatArray, ed: FloatArray, a_ref: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """See the module docstring."""
        p = self.params
        rhs = np.stack([a_ref + p.lam * ed, ed + p.lam * e], axis=1)
        sol = inverse(p.jacobian_scale * J, rhs, p.damping)
        s = sol[:, 1]
        self.telemetry["s"][:] = s
        switch = np.sign(s) if p.boundary == 0.0 else np.clip(s / p.boundary, -1.0, 1.0)
        return sol[:, 0] + p.bound * switch
