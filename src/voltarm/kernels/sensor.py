"""The sensor between the plant and the controller (numba): white noise on q and qd, encoder
quantisation of q, a delay of whole ticks (:class:`voltarm.uncertainty.Sensor`).

The noise comes from the sensor's own ``numpy.random.Generator``, which numba draws from in
place (the same stream, number for number, as NumPy's ``normal``), so the Python loop and the
compiled loop measure the same values.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit, types
from numba.extending import overload


class SensorKernel(NamedTuple):
    """A sensor for the kernels.

    Attributes:
        active: False for an ideal sensor (the controller sees the state itself).
        noise_q, noise_qd: Standard deviations of the white noise on q and qd.
        quantization: Encoder resolution on q (0: none).
        delay: The delay in ticks.
        buffer: The last ``delay + 1`` measurements ``[q, qd]``, a ring, (delay + 1, 2 n).
        taken: Measurements taken so far, (1,) int.
        out: The measurement handed to the controller, (2 n,).
        rng: The noise generator.
    """

    active: bool
    noise_q: float
    noise_qd: float
    quantization: float
    delay: int
    buffer: np.ndarray
    taken: np.ndarray
    out: np.ndarray
    rng: Any


@njit(cache=True, error_model="numpy")
def sense(x: np.ndarray, n: int, sk: SensorKernel) -> np.ndarray:  # pragma: no cover - compiled
    """The measurement of ``x = [q, qd, ...]`` at this tick (call once per tick): noise
    (``q`` first, then ``qd``), quantisation of q, then the delay line. Returns ``sk.out``."""
    c = sk.taken[0]
    slot = c % (sk.delay + 1)
    row = sk.buffer[slot]
    for i in range(n):
        row[i] = x[i]
    for i in range(n):
        row[n + i] = x[n + i]
    if sk.noise_q > 0.0:
        for i in range(n):
            row[i] += 0.0 + sk.noise_q * sk.rng.standard_normal()
    if sk.noise_qd > 0.0:
        for i in range(n):
            row[n + i] += 0.0 + sk.noise_qd * sk.rng.standard_normal()
    if sk.quantization > 0.0:
        for i in range(n):
            row[i] = np.rint(row[i] / sk.quantization) * sk.quantization
    sk.taken[0] = c + 1
    src = sk.buffer[max(0, c - sk.delay) % (sk.delay + 1)]
    for i in range(2 * n):
        sk.out[i] = src[i]
    return sk.out


def measured(x: np.ndarray, n: int, sensor: SensorKernel | None) -> np.ndarray:
    """What the controller measures of x (compiled code only): x itself for the ideal sensor
    (None), else :func:`sense`; chosen when the caller is compiled, so that a loop with the
    ideal sensor does not compile the sensor's code."""
    raise NotImplementedError("measured is called from compiled code")


@overload(measured, jit_options={"cache": True})  # type: ignore[typeddict-unknown-key]
def _measured(x, n, sensor):  # type: ignore[no-untyped-def]
    if isinstance(sensor, types.NoneType):
        return lambda x, n, sensor: x
    return lambda x, n, sensor: sense(x, n, sensor)
