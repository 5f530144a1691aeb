"""The LuGre bristle at a motor shaft, compiled (numba): the torque a step's mechanics see and the
deflection after the step, each exact for a held speed (:mod:`voltarm.actuators.lugre` writes
the same in numpy and says why).
"""

from __future__ import annotations

import numpy as np

from voltarm.kernels.jit import no_alloc_inline

#: Below this ``|a h|``, ``phi2`` is its Taylor series (as :mod:`voltarm.actuators.lugre`).
_SERIES = 1e-2


@no_alloc_inline
def _phis(x: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """``phi1(x) = (e^x - 1) / x`` and ``phi2(x) = (e^x - 1 - x) / x^2``."""
    if x == 0.0:
        return 1.0, 0.5
    e1 = np.expm1(x)
    p1 = e1 / x
    if abs(x) < _SERIES:
        return p1, 0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0 + x / 720.0)))
    return p1, (e1 - x) / (x * x)


@no_alloc_inline
def _decay(w: float, s0: float, fc: float, fs: float, vs: float) -> float:  # pragma: no cover
    """``a = -s0 |w| / g(w)``, ``g`` the Stribeck curve."""
    ratio = w / vs
    return -s0 * abs(w) / (fc + (fs - fc) * np.exp(-ratio * ratio))


@no_alloc_inline
def mean_torque(
    z0: float, w: float, h: float, s0: float, s1: float, fc: float, fs: float, vs: float
) -> float:  # pragma: no cover - compiled
    """The friction torque at the shaft averaged over a step of h from ``z0`` at the held speed
    w [N m] (h = 0: the instantaneous ``s0 z + s1 dz/dt``)."""
    a = _decay(w, s0, fc, fs, vs)
    p1, p2 = _phis(a * h)
    return s0 * z0 + (s0 * h * p2 + s1 * p1) * (a * z0 + w)


@no_alloc_inline
def advance(
    z0: float, w: float, h: float, s0: float, fc: float, fs: float, vs: float
) -> float:  # pragma: no cover - compiled
    """The deflection after a step of h from ``z0`` at the held speed w [rad]."""
    a = _decay(w, s0, fc, fs, vs)
    p1, _ = _phis(a * h)
    return z0 + h * p1 * (a * z0 + w)


@no_alloc_inline
def rate(
    z: float, w: float, s0: float, fc: float, fs: float, vs: float
) -> float:  # pragma: no cover - compiled
    """``dz/dt = a z + w`` [rad/s]."""
    return _decay(w, s0, fc, fs, vs) * z + w
