"""The ``motors`` key of an experiment: a table file, an inline table, or a partial table.

One rule, here: a partial table (:class:`~voltarm.config.schema.MotorTable` without every
parameter) sets the entries it gives on top of the table of its ``file``, of the catalogue motors
its ``motor`` names (their datasheets converted, :mod:`voltarm.actuators.datasheet`), or,
without either, of the arm's default motors (:meth:`~voltarm.actuators.MotorBank.
for_effort_limits`). An override of one entry (``--set motors.r=0.01``) on a config whose
``motors:`` names a file makes that file the base of such a table (:func:`file_as_base`), so the
entry lands on top of the file's table. ``thermal`` and ``saturation`` attach the windings'
heating and the drive's limits (:class:`~voltarm.actuators.thermal.Thermal`,
:class:`~voltarm.actuators.limits.DriveLimits`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from voltarm.actuators import MotorBank
from voltarm.actuators.cogging import Cogging
from voltarm.actuators.datasheet import CATALOGUE, Datasheet, load_datasheet
from voltarm.actuators.dc_motor import PARAMETERS
from voltarm.actuators.limits import DriveLimits
from voltarm.actuators.lugre import LuGre
from voltarm.actuators.thermal import Thermal
from voltarm.config.schema import MotorTable
from voltarm.errors import MotorParameterError

_EXTRAS = ("file", "motor", "thermal", "saturation", "cogging", "lugre")


def file_as_base(raw: dict[str, Any], parts: Sequence[str]) -> None:
    """Before ``motors.<entry>`` is set in the raw mapping (``parts`` the key's parts): when
    ``motors:`` names a file, make it ``{file: <name>}``, a partial table on top of the file."""
    if len(parts) > 1 and parts[0] == "motors" and isinstance(raw.get("motors"), str):
        raw["motors"] = {"file": raw["motors"]}


def datasheets(
    motor: str | list[str] | dict[str, str], joint_names: Sequence[str]
) -> list[Datasheet]:
    """The catalogue's datasheet of every joint's motor (one name for all, one per joint, or a
    mapping joint -> name).

    Raises:
        ConfigError: On a name not in the catalogue.
        MotorParameterError: On a count or joints that do not match the arm's.
    """
    if isinstance(motor, str):
        names = [motor] * len(joint_names)
    elif isinstance(motor, dict):
        if set(motor) != set(joint_names):
            raise MotorParameterError(
                "motor",
                f"the joints {sorted(motor)} are not the arm's",
                f"give exactly {', '.join(joint_names)}",
                "motors",
            )
        names = [motor[j] for j in joint_names]
    else:
        names = list(motor)
        if len(names) != len(joint_names):
            raise MotorParameterError(
                "motor",
                f"{len(names)} names for {len(joint_names)} joints",
                "give one name, or one per joint",
                "motors",
            )
    return [load_datasheet(name) for name in names]


def _catalogue_table(sheets: list[Datasheet], given: dict[str, Any]) -> dict[str, Any]:
    if "r" not in given:
        raise MotorParameterError(
            "r",
            "a catalogue motor needs its gear",
            "give motors.r, the gear ratio joint/motor of each joint (0.01 is 100:1)",
            "motors",
        )
    converted = [s.model() for s in sheets]
    table: dict[str, Any] = {p: [c[p] for c in converted] for p in PARAMETERS if p != "r"}
    table.update(given)
    return table


def _thermal(motors: MotorTable, sheets: list[Datasheet] | None, names: Sequence[str]) -> Thermal:
    assert motors.thermal is not None
    keys: dict[str, Any] = {}
    given = {k: v for k, v in motors.thermal.model_dump().items()
             if v is not None and k != "nodes"}  # fmt: skip
    housing = any(k.startswith("housing_") for k in given)
    nodes = 2 if housing else motors.thermal.nodes  # a housing given is the second node
    tables = [s.thermal(nodes) for s in sheets] if sheets is not None else []
    if tables and all(tables):
        for key in tables[0]:
            keys[key] = [t[key] for t in tables]
    elif nodes == 2 and not housing:
        raise MotorParameterError("thermal.nodes", "2 needs catalogue motors whose datasheets "
                                  "give both thermal resistances and time constants",
                                  "name such motors in motors.motor, or give the housing_* keys",
                                  "motors")  # fmt: skip
    for prefix in ("", "housing_"):  # the config's own pair replaces the datasheet's
        node = [prefix + k for k in ("resistance", "capacitance", "timeconst")]
        if set(node) & set(given):
            for key in node:
                keys.pop(key, None)
    keys.update(given)
    return Thermal.create(names, **keys)


def motor_bank(
    motors: Path | MotorTable | None, joint_names: Sequence[str], efforts: Sequence[float]
) -> MotorBank:
    """The motor bank of a validated ``motors`` key.

    Args:
        motors: A table file, an inline table (whole or partial), or None.
        joint_names: The arm's active joints.
        efforts: Their effort limits (the URDF's), which size the default motors' gears.

    Returns:
        The file's table; a whole inline table; a partial table's entries on top of its file's
        table, of its catalogue motors or of the default motors; without ``motors``, the default
        motors. With ``thermal`` or ``saturation``, the bank carries them.

    Raises:
        ConfigError: If the table file is missing or not a mapping, or a motor is not in the
            catalogue.
        MotorParameterError: If a parameter is invalid (the message names its source).
    """
    if motors is None:
        return MotorBank.for_effort_limits(joint_names, efforts)
    if not isinstance(motors, MotorTable):
        return MotorBank.from_yaml(motors, joint_names)
    dumped = motors.model_dump()
    given = {k: v for k, v in dumped.items() if k not in _EXTRAS and v is not None}
    sheets = None if motors.motor is None else datasheets(motors.motor, joint_names)
    if sheets is not None:
        bank = MotorBank.from_mapping(_catalogue_table(sheets, given), joint_names, "motors")
    elif motors.file is None and len(given) == len(PARAMETERS):
        bank = MotorBank.from_mapping(given, joint_names, source="motors")
    else:
        base = (
            MotorBank.from_yaml(motors.file, joint_names)
            if motors.file is not None
            else MotorBank.for_effort_limits(joint_names, efforts)
        )
        table: dict[str, Any] = {p: getattr(base, p).tolist() for p in PARAMETERS}
        table.update(given)
        bank = MotorBank.from_mapping(table, joint_names, source="motors")
    thermal = None if motors.thermal is None else _thermal(motors, sheets, joint_names)
    limits = None
    if motors.saturation is not None:
        limits = DriveLimits.create(joint_names, **motors.saturation.model_dump())
    cogging = None
    if motors.cogging is not None:
        cogging = Cogging.create(joint_names, **motors.cogging.model_dump())
    lugre = None
    if motors.lugre is not None:
        lugre = LuGre.create(joint_names, **motors.lugre.model_dump())
    if thermal is None and limits is None and cogging is None and lugre is None:
        return bank
    return dataclasses.replace(bank, thermal=thermal, limits=limits, cogging=cogging,
                               lugre=lugre)  # fmt: skip


def motor_file(motors: Path | MotorTable | None) -> Path | None:
    """The table file a validated ``motors`` key reads, if any."""
    return motors if isinstance(motors, Path) else getattr(motors, "file", None)


def datasheet_files(motors: Path | MotorTable | None) -> list[Path]:
    """The catalogue's datasheet files a validated ``motors`` key reads (its ``motor`` names),
    each once, in order."""
    motor = getattr(motors, "motor", None)
    if motor is None:
        return []
    names = [motor] if isinstance(motor, str) else list(motor.values() if isinstance(motor, dict)
                                                             else motor)  # fmt: skip
    return [CATALOGUE / f"{name}.yaml" for name in dict.fromkeys(names)]
