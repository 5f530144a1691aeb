"""The winding's heating: one lumped thermal node per motor, with MuJoCo ``dcmotor``'s keys.

Per motor (docs/model.md, "Heating"), the winding temperature ``T`` [°C] is a plant state:

    C dT/dt = R(T) I^2 - (T - ambient) / resistance,   R(T) = R (1 + tempcoef (T - reftemp))

and ``R(T)`` is the armature circuit's resistance. ``resistance`` [K/W] is the thermal
resistance winding to ambient, ``capacitance`` [J/K] the heat capacity, ``timeconst =
resistance x capacitance`` [s]: two of the three give the third.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.errors import MotorParameterError

FloatArray = np.ndarray

#: Key -> (description, unit, lowest, highest) of the thermal model (the keys of MuJoCo's
#: ``dcmotor`` ``thermal`` attribute).
THERMAL_KEYS: dict[str, tuple[str, str, float, float]] = {
    "resistance": ("thermal resistance winding to ambient", "K/W", 1e-6, 1e6),
    "capacitance": ("thermal capacitance of the winding", "J/K", 1e-6, 1e9),
    "timeconst": ("thermal time constant, resistance x capacitance", "s", 1e-6, 1e12),
    "tempcoef": ("temperature coefficient of the resistance", "1/K", 0.0, 0.1),
    "reftemp": ("temperature at which R is given", "°C", -273.15, 1000.0),
    "ambient": ("ambient temperature", "°C", -273.15, 1000.0),
}

#: Two of ``resistance, capacitance, timeconst`` given as three must agree to this share.
TIMECONST_AGREEMENT = 1e-6


def joint_array(
    values: Any,
    key: str,
    n: int,
    joint_names: Sequence[str],
    source: str,
    bounds: tuple[float, float],
    unit: str,
    strict_low: bool = False,
) -> FloatArray:
    """A read-only (n,) array of a scalar, one value per joint, or a mapping joint -> value,
    each finite and within ``bounds`` (above the lower bound with ``strict_low``).

    Raises:
        MotorParameterError: Naming the key, the joint and the valid range.
    """
    if isinstance(values, Mapping):
        if set(values) != set(joint_names):
            raise MotorParameterError(
                key,
                f"the joints {sorted(values)} are not the arm's",
                f"give exactly {', '.join(joint_names)}",
                source,
            )
        values = [values[j] for j in joint_names]
    items = values if isinstance(values, list | tuple | np.ndarray) else [values]
    if any(isinstance(v, bool) or not isinstance(v, int | float | np.number) for v in items):
        raise MotorParameterError(key, f"{values!r} is not a number", "give numbers", source)
    arr = np.array(values, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise MotorParameterError(
            key,
            f"{arr.size} values for {n} joints",
            "give one value per joint or a single scalar",
            source,
        )
    low, high = bounds
    for name, value in zip(joint_names, arr, strict=True):
        bad_low = value <= low if strict_low else value < low
        if not np.isfinite(value) or bad_low or value > high:
            rel = ">" if strict_low else ">="
            raise MotorParameterError(
                key,
                f"value {value:g} for joint {name!r} is out of range",
                f"it must be {rel} {low:g} and <= {high:g} [{unit}]",
                source,
            )
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Thermal:
    """The single-node thermal model of each motor, read-only (n,) arrays.

    Attributes:
        resistance: Thermal resistance winding to ambient [K/W].
        capacitance: Heat capacity of the node [J/K].
        tempcoef: Temperature coefficient of the armature resistance [1/K].
        reftemp: Temperature at which the motor table's ``R`` holds [°C].
        ambient: Ambient temperature, and the winding's at t = 0 [°C].
        stop_above: The run stops when a winding passes this (``monitor.
            max_winding_temperature`` with ``overheating: stop``) [°C]; None: never.
    """

    resistance: FloatArray
    capacitance: FloatArray
    tempcoef: FloatArray
    reftemp: FloatArray
    ambient: FloatArray
    stop_above: float | None = None

    @property
    def timeconst(self) -> FloatArray:
        """``resistance x capacitance`` [s]."""
        return self.resistance * self.capacitance

    @classmethod
    def create(
        cls, joint_names: Sequence[str], source: str = "motors.thermal", **keys: Any
    ) -> Thermal:
        """The model from the keys of :data:`THERMAL_KEYS` (None: not given). Two of
        ``resistance, capacitance, timeconst`` are needed; given all three they must agree.
        ``tempcoef`` defaults to copper's 0.0039 1/K, ``reftemp`` and ``ambient`` to 25 °C.

        Raises:
            MotorParameterError: On a missing or unknown key, a value out of range, or three
                that disagree.
        """
        unknown = sorted(set(keys) - set(THERMAL_KEYS))
        if unknown:
            raise MotorParameterError(
                f"thermal.{unknown[0]}", "unknown key", f"valid: {', '.join(THERMAL_KEYS)}", source
            )
        n = len(joint_names)
        given = {k: v for k, v in keys.items() if v is not None}
        defaults = {"tempcoef": 0.0039, "reftemp": 25.0, "ambient": 25.0}
        arrays = {}
        for key, value in {**defaults, **given}.items():
            _, unit, low, high = THERMAL_KEYS[key]
            strict = key in ("resistance", "capacitance", "timeconst")
            arrays[key] = joint_array(
                value,
                f"thermal.{key}",
                n,
                joint_names,
                source,
                (0.0 if strict else low, high),
                unit,
                strict,
            )
        three = [k for k in ("resistance", "capacitance", "timeconst") if k in arrays]
        if len(three) < 2:
            raise MotorParameterError(
                "thermal",
                f"only {', '.join(three) or 'none'} given",
                "give two of resistance [K/W], capacitance [J/K] and timeconst [s]",
                source,
            )
        R_th = arrays.get("resistance")
        C_th = arrays.get("capacitance")
        tau = arrays.get("timeconst")
        if R_th is None:
            assert tau is not None and C_th is not None
            R_th = tau / C_th
        elif C_th is None:
            assert tau is not None
            C_th = tau / R_th
        elif tau is not None and np.any(np.abs(R_th * C_th - tau) > TIMECONST_AGREEMENT * tau):
            raise MotorParameterError(
                "thermal.timeconst",
                "differs from resistance x capacitance",
                "give two of the three",
                source,
            )
        return cls(
            resistance=np.asarray(R_th),
            capacitance=np.asarray(C_th),
            tempcoef=arrays["tempcoef"],
            reftemp=arrays["reftemp"],
            ambient=arrays["ambient"],
        )

    def winding_resistance(self, R: FloatArray, temperature: FloatArray) -> FloatArray:
        """``R(T) = R (1 + tempcoef (T - reftemp))`` [ohm]."""
        return R * (1.0 + self.tempcoef * (temperature - self.reftemp))

    def rate(self, R: FloatArray, temperature: FloatArray, current: FloatArray) -> FloatArray:
        """``dT/dt = (R(T) I^2 - (T - ambient) / resistance) / capacitance`` [K/s]."""
        heat = self.winding_resistance(R, temperature) * current**2
        return (heat - (temperature - self.ambient) / self.resistance) / self.capacitance
