"""The amplifier, once: commanded voltage -> the voltage applied at the motor terminals.

The applied voltage is ``clip(v_cmd, -v_max, v_max)``, each motor at its own limit (the ``sat``
of the paper's eq. 16). :func:`amplifier_into` is the rule, compiled into the plant's sampling
period and the closed loop; :func:`amplify` is the same kernel called from Python (the Pinocchio
plant, the Python loop), so every path applies the same voltage.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voltarm.kernels.jit import no_alloc


@no_alloc
def amplifier_into(v: np.ndarray, v_max: np.ndarray, out: np.ndarray) -> bool:  # pragma: no cover
    """``out = clip(v, -v_max, v_max)``, the voltage the amplifier applies; False if some
    ``v`` is not finite."""
    finite = True
    for k in range(v.shape[0]):
        finite = finite and np.isfinite(v[k])
        out[k] = min(max(v[k], -v_max[k]), v_max[k])
    return finite


@njit(cache=True, error_model="numpy")
def amplify(v: np.ndarray, v_max: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """:func:`amplifier_into` into a new array: the applied voltage [V]."""
    out = np.empty(v.shape[0])
    amplifier_into(v, v_max, out)
    return out
