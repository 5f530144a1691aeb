"""A motor as it is sold: its datasheet, and the model's parameters converted from it.

A datasheet gives the values in the units motor makers print (rpm, mN m, mH, g cm^2, mA);
:meth:`Datasheet.model` converts them to the SI parameters of :class:`~voltarm.actuators.
MotorBank` and :meth:`Datasheet.thermal` to the single-node thermal model of
:class:`~voltarm.actuators.thermal.Thermal`, with the conversions of docs/model.md ("Motors as
they are sold"). The catalogue under ``robots/motors/`` holds one datasheet per file, named by
the file's stem (:func:`catalogue`, :func:`load_datasheet`).
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import Any

from pydantic import PositiveFloat, ValidationError, model_validator

from voltarm.errors import ConfigError, MotorParameterError
from voltarm.safe_yaml import load_yaml
from voltarm.validation import StrictModel, read_text

#: The folder of the shipped catalogue: ``robots/motors/`` of the repository.
CATALOGUE = Path(__file__).resolve().parents[3] / "robots" / "motors"

#: rad/s per rpm.
RPM = 2.0 * math.pi / 60.0
#: Copper's temperature coefficient of resistance near 25 °C [1/K], the default ``tempcoef``.
COPPER_TEMPCOEF = 0.0039
#: The temperature at which datasheets give the terminal resistance [°C].
DATASHEET_TEMPERATURE = 25.0
#: The largest disagreement allowed between a datasheet's stall torque or no-load speed and the
#: value its other entries give (``Km V / R``; ``(V - R I0) / Kb``), and between its torque and
#: speed constants (``Km Kn = 60 / (2 pi)``), as a share: real datasheets agree to rounding.
CONSISTENCY = 0.05


class Datasheet(StrictModel):
    """One motor's datasheet, in the units the makers print (each key's unit beside it).

    ``terminal_resistance`` may be left out when the stall torque is given (``R = Km V /
    stall_torque``); the torque constant or the speed constant may be left out when the other is
    given, both when the no-load speed is (``Kb = (V - R I0) / n0``); the inductance or the
    electrical time constant may be left out when the other is given.
    """

    description: str = ""
    nominal_voltage: PositiveFloat  # [V]
    no_load_speed: PositiveFloat | None = None  # [rpm]
    no_load_current: float = 0.0  # [mA]
    stall_torque: PositiveFloat | None = None  # [mN m]
    terminal_resistance: PositiveFloat | None = None  # [ohm]
    terminal_inductance: PositiveFloat | None = None  # [mH]
    electrical_time_constant: PositiveFloat | None = None  # [ms]
    torque_constant: PositiveFloat | None = None  # [mN m/A]
    speed_constant: PositiveFloat | None = None  # [rpm/V]
    rotor_inertia: PositiveFloat  # [g cm^2]
    nominal_current: PositiveFloat | None = None  # [A], the largest continuous current
    thermal_resistance_housing_ambient: PositiveFloat | None = None  # [K/W]
    thermal_resistance_winding_housing: PositiveFloat | None = None  # [K/W]
    thermal_time_constant_winding: PositiveFloat | None = None  # [s]
    thermal_time_constant_motor: PositiveFloat | None = None  # [s]
    max_winding_temperature: float | None = None  # [°C]

    @model_validator(mode="after")
    def _enough(self) -> Datasheet:
        if self.no_load_current < 0:
            raise ValueError("no_load_current must be >= 0 [mA]")
        if self.terminal_inductance is None and self.electrical_time_constant is None:
            raise ValueError("give terminal_inductance [mH] or electrical_time_constant [ms]")
        if (
            self.torque_constant is None
            and self.speed_constant is None
            and (self.no_load_speed is None)
        ):
            raise ValueError(
                "give torque_constant [mN m/A], speed_constant [rpm/V] or no_load_speed [rpm]"
            )
        if self.terminal_resistance is None and self.stall_torque is None:
            raise ValueError("give terminal_resistance [ohm] or stall_torque [mN m]")
        return self

    # --- the conversions of docs/model.md ----------------------------------------------------

    def constants(self) -> tuple[float, float]:
        """``(Km [N m/A], Kb [V s/rad])``: from the torque constant (``Km = kt / 1000``) and the
        speed constant (``Kb = 1 / (kn RPM)``), each standing in for the other when it is
        missing; without both, from the no-load point, ``Kb = (V - R I0) / (n0 RPM)`` (with the
        resistance, else ``V / (n0 RPM)``), and ``Km = Kb``."""
        km = None if self.torque_constant is None else 1e-3 * self.torque_constant
        kb = None if self.speed_constant is None else 1.0 / (self.speed_constant * RPM)
        if km is None and kb is None:
            assert self.no_load_speed is not None
            drop = 0.0
            if self.terminal_resistance is not None:
                drop = self.terminal_resistance * 1e-3 * self.no_load_current
            kb = (self.nominal_voltage - drop) / (self.no_load_speed * RPM)
        km = kb if km is None else km
        kb = km if kb is None else kb
        assert km is not None and kb is not None
        return km, kb

    def resistance(self) -> float:
        """``R`` [ohm]: the terminal resistance, else ``Km V / stall_torque``."""
        if self.terminal_resistance is not None:
            return float(self.terminal_resistance)
        assert self.stall_torque is not None
        return self.constants()[0] * self.nominal_voltage / (1e-3 * self.stall_torque)

    def model(self) -> dict[str, float]:
        """The parameters of :class:`~voltarm.actuators.MotorBank` but the gear ``r``:
        ``R``; ``L = mH / 1000`` (or ``R t_e``); ``Km, Kb`` (:meth:`constants`); ``J = g cm^2 x
        1e-7``; ``B = Km I0 / w0``, the viscous damping that draws the no-load current at the
        no-load speed ``w0 = (V - R I0) / Kb``; ``v_max`` the nominal voltage."""
        R = self.resistance()
        km, kb = self.constants()
        if self.terminal_inductance is not None:
            L = 1e-3 * self.terminal_inductance
        else:
            assert self.electrical_time_constant is not None
            L = 1e-3 * self.electrical_time_constant * R
        i0 = 1e-3 * self.no_load_current
        w0 = (self.nominal_voltage - R * i0) / kb
        B = km * i0 / w0 if i0 > 0 and w0 > 0 else 1e-9
        return {
            "R": R,
            "L": L,
            "Kb": kb,
            "Km": km,
            "J": 1e-7 * self.rotor_inertia,
            "B": B,
            "v_max": float(self.nominal_voltage),
        }

    def thermal(self, nodes: int = 1) -> dict[str, float]:
        """The thermal model's keys (docs/model.md). One node: ``resistance`` winding to
        ambient, the sum of the two datasheet resistances [K/W]; ``timeconst`` the motor's
        thermal time constant [s] (the slow, dominant one). Two nodes: the winding's
        ``resistance`` (to the housing) and ``timeconst``, and the housing's
        ``housing_resistance`` (to ambient) and ``housing_timeconst`` (the motor's). Both:
        copper's ``tempcoef``; ``reftemp`` 25 °C, where datasheets give R. Empty when the
        datasheet has no thermal data (or, for two nodes, no winding time constant)."""
        r1, r2 = self.thermal_resistance_winding_housing, self.thermal_resistance_housing_ambient
        tau, tau_w = self.thermal_time_constant_motor, self.thermal_time_constant_winding
        if r1 is None or r2 is None or tau is None or (nodes == 2 and tau_w is None):
            return {}
        copper = {"tempcoef": COPPER_TEMPCOEF, "reftemp": DATASHEET_TEMPERATURE}
        if nodes == 2:
            assert tau_w is not None
            return {"resistance": r1, "timeconst": float(tau_w), "housing_resistance": r2,
                    "housing_timeconst": float(tau), **copper}  # fmt: skip
        return {"resistance": r1 + r2, "timeconst": float(tau), **copper}

    def check(self, source: str) -> None:
        """Refuse a datasheet whose entries disagree by more than :data:`CONSISTENCY`: the
        stall torque against ``Km V / R``, the no-load speed against ``(V - R I0) / Kb``, the
        torque constant against the speed constant.

        Raises:
            MotorParameterError: Naming the entries and the two values.
        """
        p = self.model()
        V, R, km, kb = self.nominal_voltage, p["R"], p["Km"], p["Kb"]
        pairs = []
        if self.stall_torque is not None and self.terminal_resistance is not None:
            pairs.append(("stall_torque", 1e-3 * self.stall_torque, km * V / R, "mN m", 1e3))
        if self.no_load_speed is not None and (self.torque_constant or self.speed_constant):
            w0 = (V - R * 1e-3 * self.no_load_current) / kb
            pairs.append(("no_load_speed", self.no_load_speed * RPM, w0, "rpm", 1 / RPM))
        if self.torque_constant is not None and self.speed_constant is not None:
            pairs.append(("speed_constant", kb, km, "", 1.0))
        for key, given, implied, unit, scale in pairs:
            if abs(given - implied) > CONSISTENCY * abs(implied):
                what = (
                    f"the torque constant implies {1 / (km * RPM):.4g} rpm/V"
                    if key == "speed_constant"
                    else f"the other entries give {scale * implied:.4g} {unit}"
                )
                raise MotorParameterError(
                    key,
                    f"{scale * given:.4g} {unit} disagrees with the datasheet: {what}",
                    f"a datasheet's entries agree to {100 * CONSISTENCY:g} %",
                    source,
                )


def catalogue(folder: Path | None = None) -> list[str]:
    """The names of the motors in the catalogue (``robots/motors/*.yaml``), sorted."""
    return sorted(p.stem for p in (folder or CATALOGUE).glob("*.yaml"))


@cache
def load_datasheet(name: str, folder: Path | None = None) -> Datasheet:
    """The catalogue's motor ``name`` (``robots/motors/<name>.yaml``), checked.

    Raises:
        ConfigError: If there is no such motor (naming the catalogue's) or the file is not a
            datasheet.
        MotorParameterError: If its entries disagree (:meth:`Datasheet.check`).
    """
    root = folder or CATALOGUE
    path = root / f"{name}.yaml"
    if "/" in name or not path.is_file():
        known = ", ".join(catalogue(root)) or "none"
        raise ConfigError(
            f"motors.motor: no motor {name!r} in the catalogue {root}; known: {known}"
        )
    raw: Any = load_yaml(read_text(path, "motor datasheet"), f"motor datasheet {str(path)!r}")
    try:
        sheet = Datasheet.model_validate(raw)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "(top)"
        raise ConfigError(f"motor datasheet {str(path)!r}: {where}: {first['msg']}") from None
    sheet.check(str(path))
    return sheet
