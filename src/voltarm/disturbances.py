"""Disturbance voltages ``phi`` in the armature circuits (paper eq. 8).

A disturbance maps the tick times ``t`` (N,) to ``phi`` (N, n) [V]; the loop evaluates the whole
run at once and holds each value over its sampling period, like the controller's voltage. Each
disturbance acts on all motors or on a chosen subset.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from voltarm.errors import ParameterError

FloatArray = np.ndarray


class Disturbance(ABC):
    """A disturbance voltage on some of the n motors.

    Args:
        n: Number of motors.
        motors: Indices of the motors it acts on (``None``: all).
        amplitude: Amplitude [V], one number or one per selected motor.
    """

    def __init__(
        self, n: int, motors: Sequence[int] | None, amplitude: float | Sequence[float]
    ) -> None:
        self.n = int(n)
        idx = np.arange(n) if motors is None else np.asarray(list(motors), dtype=int)
        if idx.size == 0 or np.any(idx < 0) or np.any(idx >= n):
            raise ParameterError(f"disturbance motors {list(idx)} must be indices in [0, {n})")
        self.mask = np.zeros(n)
        amp = np.broadcast_to(np.asarray(amplitude, dtype=float), idx.shape)
        self.mask[idx] = amp

    @abstractmethod
    def sample(self, t: FloatArray) -> FloatArray:
        """``phi`` at times ``t`` (N,), as (N, n) [V]."""


class ProfileDisturbance(Disturbance):
    """A disturbance whose every motor follows one time profile, scaled per motor."""

    @abstractmethod
    def shape(self, t: FloatArray) -> FloatArray:
        """The time profile (N,), multiplied by the per-motor amplitude."""

    def sample(self, t: FloatArray) -> FloatArray:
        """``phi`` at times ``t`` (N,), as (N, n) [V]."""
        return self.shape(np.asarray(t, dtype=float))[:, None] * self.mask[None, :]


class PulseTrain(ProfileDisturbance):
    """Rectangular pulses: ``amplitude`` while ``t >= delay`` and ``(t - delay) mod period`` is
    below ``width * period``, else 0 (Simulation 2: period 2 s, 2 V, delay 0.7 s, width 30 %).

    Args:
        period: Pulse period [s].
        width: Pulse width as a fraction of the period, in (0, 1].
        delay: Time of the first rising edge [s].
    """

    def __init__(
        self,
        n: int,
        period: float,
        amplitude: float | Sequence[float],
        delay: float = 0.0,
        width: float = 0.5,
        motors: Sequence[int] | None = None,
    ) -> None:
        super().__init__(n, motors, amplitude)
        if not period > 0 or not 0 < width <= 1 or delay < 0:
            raise ParameterError("pulse train needs period > 0, 0 < width <= 1, delay >= 0")
        self.period = float(period)
        self.width = float(width)
        self.delay = float(delay)

    def shape(self, t: FloatArray) -> FloatArray:
        phase = np.mod(t - self.delay, self.period)
        return ((t >= self.delay) & (phase < self.width * self.period)).astype(float)


class Step(ProfileDisturbance):
    """A step of ``amplitude`` from time ``time`` on [s]."""

    def __init__(
        self,
        n: int,
        amplitude: float | Sequence[float],
        time: float = 0.0,
        motors: Sequence[int] | None = None,
    ) -> None:
        super().__init__(n, motors, amplitude)
        self.time = float(time)

    def shape(self, t: FloatArray) -> FloatArray:
        return (t >= self.time).astype(float)


class Sine(ProfileDisturbance):
    """``amplitude * sin(2 pi frequency t + phase)`` [V]; frequency [Hz], phase [rad]."""

    def __init__(
        self,
        n: int,
        amplitude: float | Sequence[float],
        frequency: float,
        phase: float = 0.0,
        motors: Sequence[int] | None = None,
    ) -> None:
        super().__init__(n, motors, amplitude)
        if not frequency > 0:
            raise ParameterError("sine frequency must be > 0 [Hz]")
        self.frequency = float(frequency)
        self.phase = float(phase)

    def shape(self, t: FloatArray) -> FloatArray:
        return np.sin(2.0 * np.pi * self.frequency * t + self.phase)


class Noise(Disturbance):
    """Seeded white Gaussian noise, one independent sample per tick and motor; ``amplitude`` is
    the standard deviation [V]. The same seed and tick times give the same samples. Times that
    start later than 0 (a later segment of a long run) draw from a stream keyed by the seed and
    the first time, so the segments of a long run do not repeat each other's noise."""

    def __init__(
        self,
        n: int,
        amplitude: float | Sequence[float],
        seed: int = 0,
        motors: Sequence[int] | None = None,
    ) -> None:
        super().__init__(n, motors, amplitude)
        self.seed = int(seed)

    def sample(self, t: FloatArray) -> FloatArray:
        t = np.asarray(t)
        start = round(float(t[0]) * 1e6) if t.shape[0] else 0
        rng = np.random.default_rng(self.seed if start <= 0 else [self.seed, start])
        return rng.standard_normal((np.asarray(t).shape[0], self.n)) * self.mask[None, :]


def total(disturbances: Sequence[Disturbance], t: FloatArray, n: int) -> FloatArray:
    """Sum of several disturbances at times ``t``, (N, n) [V]."""
    phi = np.zeros((np.asarray(t).shape[0], n))
    for d in disturbances:
        phi += d.sample(t)
    return phi
