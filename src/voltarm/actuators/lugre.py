"""LuGre friction at each motor shaft, with the keys of MuJoCo ``dcmotor``'s ``lugre``.

Per motor (docs/model.md, "LuGre friction"), the bristle deflection ``z`` [rad] is a plant
state and the friction torque at the motor shaft is

    F = stiffness z + damping dz/dt,    dz/dt = w - stiffness |w| z / g(w),
    g(w) = coulomb + (static - coulomb) exp(-(w / stribeck)^2)

with ``w = qd / r`` the motor's speed: at rest the bristles are a spring (``stiffness``, the
pre-sliding stiffness) with a damper (``damping``); sliding steadily they settle at ``z = g(w)
sign(w) / stiffness`` and the torque is the Stribeck curve ``g(w) sign(w)``, from ``static`` at
the break-away to ``coulomb``. The joint sees ``F / r``. Viscous friction is the motor's ``B``.

The bristle equation is stiff while sliding (its rate ``stiffness |w| / g`` reaches 10^6 to
10^8 1/s for real gears), so no explicit step can take it. The plant treats it exactly for a
held speed: over each step of length h, from ``z0`` at the speed ``w``,

    z(h) = z0 + h phi1(a h) (a z0 + w),   a = -stiffness |w| / g(w),  phi1(x) = (e^x - 1) / x,

and the friction the step's mechanics see is the mean of ``F`` over the step,
:func:`mean_torque` (``stiffness z0 + (stiffness h phi2(a h) + damping phi1(a h)) (a z0 +
w)``, ``phi2(x) = (e^x - 1 - x) / x^2``): the bristle's impulse over the step, at the speed of
each stage. After the step ``z`` advances by :func:`advance` at the step's mean speed. As
``h -> 0`` this is the equation above (h = 0 gives the instantaneous torque); the error falls
with h (docs/model.md gives the measured order) and the step never blows up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.actuators.thermal import given_keys, joint_array
from voltarm.errors import MotorParameterError

FloatArray = np.ndarray

#: Key -> (description, unit, lowest, highest), in MuJoCo's order.
LUGRE_KEYS: dict[str, tuple[str, str, float, float]] = {
    "stiffness": ("bristle stiffness sigma0 at the motor shaft", "N m/rad", 0.0, 1e12),
    "damping": ("bristle damping sigma1 at the motor shaft", "N m s/rad", 0.0, 1e9),
    "coulomb": ("Coulomb (sliding) friction torque at the motor shaft", "N m", 0.0, 1e6),
    "static": ("static (break-away) friction torque, at least coulomb", "N m", 0.0, 1e6),
    "stribeck": ("Stribeck speed of the motor shaft", "rad/s", 0.0, 1e6),
}

#: Below this ``|a h|``, :func:`phi2` is its Taylor series (no cancellation).
_SERIES = 1e-2


@dataclass(frozen=True)
class LuGre:
    """LuGre friction per motor, read-only (n,) arrays at the motor shaft.

    Attributes:
        stiffness: sigma0 [N m/rad]. damping: sigma1 [N m s/rad]. coulomb: [N m].
        static: [N m], at least ``coulomb``. stribeck: [rad/s].
    """

    stiffness: FloatArray
    damping: FloatArray
    coulomb: FloatArray
    static: FloatArray
    stribeck: FloatArray

    @classmethod
    def create(cls, joint_names: Sequence[str], source: str = "motors.lugre", **keys: Any) -> LuGre:
        """The model from :data:`LUGRE_KEYS`: ``stiffness`` and ``coulomb`` required,
        ``damping`` 0, ``static`` equal to ``coulomb`` (no Stribeck dip) and ``stribeck``
        required when ``static`` exceeds ``coulomb``.

        Raises:
            MotorParameterError: On an unknown or missing key, a value out of range, or
                ``static`` below ``coulomb``.
        """
        given = given_keys("lugre", keys, tuple(LUGRE_KEYS), source)
        for key in ("stiffness", "coulomb"):
            if key not in given:
                raise MotorParameterError(f"lugre.{key}", "missing",
                                          "give stiffness [N m/rad] and coulomb [N m]",
                                          source)  # fmt: skip
        given.setdefault("damping", 0.0)
        given.setdefault("static", given["coulomb"])
        n = len(joint_names)
        arrays = {
            key: joint_array(given.get(key, 1.0), f"lugre.{key}", n, joint_names, source,
                             (low, high), unit,
                             strict_low=key in ("stiffness", "coulomb", "stribeck"))
            for key, (_, unit, low, high) in LUGRE_KEYS.items()
        }  # fmt: skip
        for j, name in enumerate(joint_names):
            if arrays["static"][j] < arrays["coulomb"][j]:
                raise MotorParameterError(
                    "lugre.static", f"{arrays['static'][j]:g} N m is below coulomb "
                    f"{arrays['coulomb'][j]:g} N m for joint {name!r}",
                    "give static >= coulomb", source)  # fmt: skip
            if arrays["static"][j] > arrays["coulomb"][j] and "stribeck" not in given:
                raise MotorParameterError(
                    "lugre.stribeck", f"missing (static > coulomb for joint {name!r})",
                    "give the Stribeck speed [rad/s]", source)  # fmt: skip
        return cls(**arrays)

    def stribeck_curve(self, w: FloatArray) -> FloatArray:
        """``g(w) = coulomb + (static - coulomb) exp(-(w / stribeck)^2)`` [N m]."""
        return self.coulomb + (self.static - self.coulomb) * np.exp(-((w / self.stribeck) ** 2))

    def decay(self, w: FloatArray) -> FloatArray:
        """``a = -stiffness |w| / g(w)`` [1/s], the bristle's rate at the speed w."""
        return -self.stiffness * np.abs(w) / self.stribeck_curve(w)

    def rate(self, z: FloatArray, w: FloatArray) -> FloatArray:
        """``dz/dt = a z + w`` [rad/s]."""
        return self.decay(w) * z + w

    def mean_torque(self, z0: FloatArray, w: FloatArray, h: float) -> FloatArray:
        """The friction torque at the motor shafts averaged over a step of h from ``z0`` at the
        held speed w [N m]; ``h = 0``: the instantaneous ``stiffness z + damping dz/dt``."""
        a = self.decay(w)
        x = a * h
        p1, p2 = phi1(x), phi2(x)
        drive = a * z0 + w
        return self.stiffness * z0 + (self.stiffness * h * p2 + self.damping * p1) * drive

    def advance(self, z0: FloatArray, w: FloatArray, h: float) -> FloatArray:
        """The bristle deflection after a step of h from ``z0`` at the held speed w [rad]."""
        a = self.decay(w)
        return z0 + h * phi1(a * h) * (a * z0 + w)

    def stage_damping(self, h: float) -> FloatArray:
        """The damping the RK4 stages of a step of h see while the shafts stick [N m s/rad]:
        ``damping + stiffness h / 2`` (:meth:`mean_torque` at ``a = 0``; the step is stable
        while ``h`` times it over the shaft's inertia is within RK4's real bound, which
        :func:`voltarm.sim.step_size.choose_step` checks)."""
        return self.damping + 0.5 * self.stiffness * h

    def energy(self, z: FloatArray) -> float:
        """The bristles' potential ``sum stiffness z^2 / 2`` [J]."""
        return float(0.5 * np.sum(self.stiffness * np.asarray(z) ** 2))


def phi1(x: FloatArray) -> FloatArray:
    """``(e^x - 1) / x``, 1 at 0."""
    x = np.asarray(x, dtype=float)
    zero = x == 0.0
    safe = np.where(zero, 1.0, x)
    return np.where(zero, 1.0, np.expm1(safe) / safe)


def phi2(x: FloatArray) -> FloatArray:
    """``(e^x - 1 - x) / x^2``, 1/2 at 0 (its Taylor series below ``|x|`` 0.01)."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < _SERIES
    safe = np.where(small, 1.0, x)
    series = 0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0 + x / 720.0)))
    return np.where(small, series, (np.expm1(safe) - safe) / (safe * safe))
