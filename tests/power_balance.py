"""The energy balance of an electric arm under voltages of time (docs/model.md, "Power balance"),
for the tests: the plant's state with two more entries, the energy supplied ``int v I`` and the
energy dissipated ``int (resistive + damping)``, integrated together."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from voltarm import ElectricArm


@dataclass(frozen=True)
class Balance:
    """Over the run [J]: ``supplied``, ``dissipated``, and ``stored`` (the change of
    ``ElectricArm.stored_energy``); ``final``: the state at the end; ``peak``: each state entry's
    largest magnitude along the way."""

    supplied: float
    dissipated: float
    stored: float
    final: np.ndarray
    peak: np.ndarray

    @property
    def error(self) -> float:
        """``supplied - dissipated - stored`` over ``supplied``."""
        return abs(self.supplied - self.dissipated - self.stored) / abs(self.supplied)


def rk4_step(f: Callable[[float, np.ndarray], np.ndarray], t: float, y: np.ndarray, h: float) -> (
    np.ndarray
):  # fmt: skip
    """One classic RK4 step of ``dy/dt = f(t, y)`` from t (the tests' own integrator, written
    apart from the plant's)."""
    k1 = f(t, y)
    k2 = f(t + h / 2, y + h / 2 * k1)
    k3 = f(t + h / 2, y + h / 2 * k2)
    k4 = f(t + h, y + h * k3)
    return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def energy_balance(
    arm: ElectricArm, x0: np.ndarray, voltage: Callable[[float], np.ndarray], seconds: float,
    h: float | None = 1e-4,
) -> Balance:  # fmt: skip
    """Integrate ``arm.derivative`` with the two energies from x0 for ``seconds``: by fixed
    RK4 steps of h, or (``h=None``, for a stiff plant) by LSODA at tolerances of 1e-10."""
    m, zero = x0.shape[0], np.zeros(arm.n)

    def aug(t: float, y: np.ndarray) -> np.ndarray:
        x, v = y[:m], voltage(t)
        p = arm.power(x, v, zero)
        return np.concatenate([arm.derivative(x, v, zero),
                               [p["input"], p["resistive"] + p["damping"]]])  # fmt: skip

    y = np.concatenate([x0, np.zeros(2)])
    peak = np.abs(y)
    if h is None:
        sol = solve_ivp(aug, (0.0, seconds), y, method="LSODA", rtol=1e-10, atol=1e-13)
        assert sol.status == 0, sol.message
        y, peak = sol.y[:, -1], np.max(np.abs(sol.y), axis=1)
    else:
        for k in range(round(seconds / h)):
            y = rk4_step(aug, k * h, y, h)
            peak = np.maximum(peak, np.abs(y))
    stored = arm.stored_energy(y[:m]) - arm.stored_energy(x0)
    return Balance(float(y[m]), float(y[m + 1]), float(stored), y[:m], peak[:m])
