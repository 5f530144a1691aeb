"""The ``motors`` key of an experiment: a table file, an inline table, or a partial table.

One rule, here: a partial table (:class:`~voltarm.config.schema.MotorTable` without every
parameter) sets the entries it gives on top of the table of its ``file``, or, without a file, of
the arm's default motors (:meth:`~voltarm.actuators.MotorBank.for_effort_limits`). An override of
one entry (``--set motors.r=0.01``) on a config whose ``motors:`` names a file makes that file
the base of such a table (:func:`file_as_base`), so the entry lands on top of the file's table.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from voltarm.actuators import MotorBank
from voltarm.actuators.dc_motor import PARAMETERS
from voltarm.config.schema import MotorTable


def file_as_base(raw: dict[str, Any], parts: Sequence[str]) -> None:
    """Before ``motors.<entry>`` is set in the raw mapping (``parts`` the key's parts): when
    ``motors:`` names a file, make it ``{file: <name>}``, a partial table on top of the file."""
    if len(parts) > 1 and parts[0] == "motors" and isinstance(raw.get("motors"), str):
        raw["motors"] = {"file": raw["motors"]}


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
        table or of the default motors; without ``motors``, the default motors.

    Raises:
        ConfigError: If the table file is missing or not a mapping.
        MotorParameterError: If a parameter is invalid (the message names its source).
    """
    if motors is None:
        return MotorBank.for_effort_limits(joint_names, efforts)
    if not isinstance(motors, MotorTable):
        return MotorBank.from_yaml(motors, joint_names)
    given = {k: v for k, v in motors.model_dump().items() if k != "file" and v is not None}
    if motors.file is None and len(given) == len(PARAMETERS):
        return MotorBank.from_mapping(given, joint_names, source="motors")
    base = (
        MotorBank.from_yaml(motors.file, joint_names)
        if motors.file is not None
        else MotorBank.for_effort_limits(joint_names, efforts)
    )
    table: dict[str, Any] = {p: getattr(base, p).tolist() for p in PARAMETERS}
    table.update(given)
    return MotorBank.from_mapping(table, joint_names, source="motors")


def motor_file(motors: Path | MotorTable | None) -> Path | None:
    """The table file a validated ``motors`` key reads, if any."""
    return motors if isinstance(motors, Path) else getattr(motors, "file", None)
