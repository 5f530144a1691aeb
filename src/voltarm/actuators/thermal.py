"""The winding's heating: one lumped thermal node per motor, with MuJoCo ``dcmotor``'s keys.

Per motor (docs/model.md, "Heating"), the winding temperature ``T`` [°C] is a plant state:

    C dT/dt = R(T) I^2 - (T - ambient) / resistance,   R(T) = R (1 + tempcoef (T - reftemp))

and ``R(T)`` is the armature circuit's resistance. ``resistance`` [K/W] is the thermal
resistance winding to ambient, ``capacitance`` [J/K] the heat capacity, ``timeconst =
resistance x capacitance`` [s]: two of the three give the third.

With a housing (``housing_resistance`` and ``housing_capacitance`` or ``housing_timeconst``, as
a datasheet's two nodes give them) the winding loses its heat to the housing, and the housing
to ambient; its temperature ``T_h`` is a plant state too:

    C dT/dt = R(T) I^2 - (T - T_h) / resistance
    C_h dT_h/dt = (T - T_h) / resistance - (T_h - ambient) / housing_resistance

``resistance`` is then the winding-to-housing resistance, ``capacitance`` the winding's.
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
    "housing_resistance": ("thermal resistance housing to ambient (two nodes)", "K/W", 1e-6, 1e6),
    "housing_capacitance": ("thermal capacitance of the housing (two nodes)", "J/K", 1e-6, 1e9),
    "housing_timeconst": ("housing_resistance x housing_capacitance", "s", 1e-6, 1e12),
}

#: Two of ``resistance, capacitance, timeconst`` given as three must agree to this share.
TIMECONST_AGREEMENT = 1e-6


def given_keys(
    section: str, keys: dict[str, Any], valid: Sequence[str], source: str
) -> dict[str, Any]:
    """The keys of a motor feature's section that are given (not None), after refusing one
    that is not in ``valid``.

    Raises:
        MotorParameterError: Naming the first unknown key and the valid ones.
    """
    unknown = sorted(set(keys) - set(valid))
    if unknown:
        raise MotorParameterError(
            f"{section}.{unknown[0]}", "unknown key", f"valid: {', '.join(valid)}", source
        )
    return {k: v for k, v in keys.items() if v is not None}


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
    """The thermal model of each motor, one node (the winding) or two (winding and housing),
    read-only (n,) arrays.

    Attributes:
        resistance: Thermal resistance winding to ambient [K/W] (to the housing with two).
        capacitance: Heat capacity of the winding's node [J/K].
        tempcoef: Temperature coefficient of the armature resistance [1/K].
        reftemp: Temperature at which the motor table's ``R`` holds [°C].
        ambient: Ambient temperature, and the winding's at t = 0 [°C].
        stop_above: The run stops when a winding passes this (``monitor.
            max_winding_temperature`` with ``overheating: stop``) [°C]; None: never.
        housing_resistance: Housing to ambient [K/W], or None: one node.
        housing_capacitance: The housing's heat capacity [J/K], or None.
    """

    resistance: FloatArray
    capacitance: FloatArray
    tempcoef: FloatArray
    reftemp: FloatArray
    ambient: FloatArray
    stop_above: float | None = None
    housing_resistance: FloatArray | None = None
    housing_capacitance: FloatArray | None = None

    @property
    def two_node(self) -> bool:
        """Whether the winding heats a housing (a second node) rather than ambient directly."""
        return self.housing_resistance is not None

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
        given = given_keys("thermal", keys, tuple(THERMAL_KEYS), source)
        n = len(joint_names)
        defaults = {"tempcoef": 0.0039, "reftemp": 25.0, "ambient": 25.0}
        arrays = {}
        for key, value in {**defaults, **given}.items():
            _, unit, low, high = THERMAL_KEYS[key]
            strict = key.removeprefix("housing_") in ("resistance", "capacitance", "timeconst")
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
        R_th, C_th = _node(arrays, "", source)
        housing = [k for k in arrays if k.startswith("housing_")]
        R_h, C_h = _node(arrays, "housing_", source) if housing else (None, None)
        return cls(
            resistance=R_th,
            capacitance=C_th,
            tempcoef=arrays["tempcoef"],
            reftemp=arrays["reftemp"],
            ambient=arrays["ambient"],
            housing_resistance=R_h,
            housing_capacitance=C_h,
        )

    def winding_resistance(self, R: FloatArray, temperature: FloatArray) -> FloatArray:
        """``R(T) = R (1 + tempcoef (T - reftemp))`` [ohm]."""
        return R * (1.0 + self.tempcoef * (temperature - self.reftemp))

    def rate(
        self, R: FloatArray, temperature: FloatArray, current: FloatArray,
        housing: FloatArray | None = None,
    ) -> FloatArray:  # fmt: skip
        """``dT/dt = (R(T) I^2 - (T - sink) / resistance) / capacitance`` [K/s], the sink the
        housing's temperature with two nodes, else ambient."""
        heat = self.winding_resistance(R, temperature) * current**2
        sink = self.ambient if housing is None else housing
        return (heat - (temperature - sink) / self.resistance) / self.capacitance

    def housing_rate(self, temperature: FloatArray, housing: FloatArray) -> FloatArray:
        """``dT_h/dt = ((T - T_h) / resistance - (T_h - ambient) / housing_resistance) /
        housing_capacitance`` [K/s] (two nodes)."""
        assert self.housing_resistance is not None and self.housing_capacitance is not None
        flow = (temperature - housing) / self.resistance
        return (flow - (housing - self.ambient) / self.housing_resistance) / (
            self.housing_capacitance)  # fmt: skip


def _node(arrays: dict[str, FloatArray], prefix: str, source: str) -> tuple[FloatArray, FloatArray]:
    """A node's ``(resistance, capacitance)`` from two of ``resistance, capacitance,
    timeconst`` (with ``prefix``), which must agree when all three are given.

    Raises:
        MotorParameterError: With fewer than two, or three that disagree.
    """
    names = [prefix + k for k in ("resistance", "capacitance", "timeconst")]
    given = [k for k in names if k in arrays]
    if len(given) < 2:
        raise MotorParameterError(
            f"thermal{'.' + prefix.rstrip('_') if prefix else ''}",
            f"only {', '.join(given) or 'none'} given",
            f"give two of {names[0]} [K/W], {names[1]} [J/K] and {names[2]} [s]",
            source,
        )
    R_th, C_th, tau = (arrays.get(k) for k in names)
    if R_th is None:
        assert tau is not None and C_th is not None
        R_th = tau / C_th
    elif C_th is None:
        assert tau is not None
        C_th = tau / R_th
    elif tau is not None and np.any(np.abs(R_th * C_th - tau) > TIMECONST_AGREEMENT * tau):
        raise MotorParameterError(f"thermal.{names[2]}", f"differs from {names[0]} x {names[1]}",
                                  "give two of the three", source)  # fmt: skip
    return np.asarray(R_th), np.asarray(C_th)
