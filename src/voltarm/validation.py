"""Validation shared by every input model: finite numbers, strict booleans, names that are names.

:class:`StrictModel` is the base of every pydantic model that reads user input (experiment
sections, controller parameters, study specs): unknown keys are refused, values are frozen, no
float may be NaN or infinite (``allow_inf_nan=False``), a boolean is never taken as a number
(``sampling_period: true`` is refused, not read as 1 s), and no number lies beyond the magnitudes
voltarm can compute with (:data:`MAGNITUDE_RULE`: ``damping: 1e308`` overflowed the check before
every run). The walk over a section's values visits a container shared by several keys (a YAML
alias) once.

:func:`check_name` is the one rule for the names that become folders (runs, compares, sweeps,
tunings): a name stays inside ``--out``.
"""

from __future__ import annotations

import math
import re
import types
import typing
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, field_validator, model_validator
from pydantic_core import PydanticCustomError

from voltarm.errors import ConfigError

#: What a folder name may be made of.
NAME_RULE = (
    "a name is letters, digits, '.', '_', '-' and '+' (no path separator, not '.' or '..', "
    "not starting with '.' or '-'), at most 100 characters"
)
_NAME = re.compile(r"[A-Za-z0-9_+][A-Za-z0-9._+-]{0,99}")


def check_name(name: object, what: str = "name") -> str:
    """``name`` if it can be a folder inside ``--out``; else a :class:`ConfigError` that states
    the rule (separators, ``..``, absolute names and hidden names are refused)."""
    if not isinstance(name, str) or not _NAME.fullmatch(name) or name in (".", ".."):
        raise ConfigError(f"{what} {name!r} cannot be a folder name: {NAME_RULE}")
    return name


def _allows_bool(annotation: Any) -> bool:
    if annotation is bool or annotation is Any:
        return True
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return any(isinstance(a, bool) for a in typing.get_args(annotation))
    if origin is None:
        return isinstance(annotation, type) and issubclass(annotation, BaseModel)
    if origin in (typing.Union, types.UnionType, typing.Annotated, list, tuple, dict):
        args = typing.get_args(annotation)
        if origin is typing.Annotated:
            args = args[:1]
        if origin is dict:
            args = args[1:]
        return any(_allows_bool(a) for a in args)
    return False


def _yaml_words(annotation: Any) -> dict[bool, str]:
    """The words of a Literal field that YAML 1.1 reads as booleans (``off`` -> False)."""
    found: dict[bool, str] = {}
    stack = [annotation]
    while stack:
        a = stack.pop()
        if typing.get_origin(a) is typing.Literal:
            for word in typing.get_args(a):
                if word in ("off", "no"):
                    found[False] = word
                elif word in ("on", "yes"):
                    found[True] = word
        else:
            stack.extend(typing.get_args(a))
    return found


#: The largest magnitude of a number in an input [SI units]: no quantity of a robot arm comes
#: near it (the observable universe weighs 1e53 kg), and the plant and the controller multiply
#: up to three inputs together (a gain, a parameter, a state), which stays inside float64
#: (1.8e308) below it.
MAGNITUDE_MAX = 1e100
#: The smallest magnitude of a number other than 0 (the Planck time is 5e-44 s): inputs are
#: divided by (periods, inductances, gear ratios), and their reciprocals stay below
#: :data:`MAGNITUDE_MAX`.
MAGNITUDE_MIN = 1e-100
#: The rule, as the messages state it.
MAGNITUDE_RULE = f"0 or of magnitude {MAGNITUDE_MIN:g} to {MAGNITUDE_MAX:g}"


def out_of_range(value: object) -> bool:
    """Whether ``value`` is a finite number outside :data:`MAGNITUDE_RULE` (a non-finite one
    is the finiteness check's to refuse)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        size = abs(float(value))
    except OverflowError:  # an int beyond float64
        return True
    return math.isfinite(size) and (size > MAGNITUDE_MAX or 0.0 < size < MAGNITUDE_MIN)


def _scalars(value: Any) -> Iterator[Any]:
    """Every scalar in ``value`` (through lists, tuples and dict values), without recursion and
    walking a container shared by several keys (a YAML alias) once."""
    seen: set[int] = set()
    stack = [value]
    while stack:
        node = stack.pop()
        if isinstance(node, dict | list | tuple):
            if id(node) not in seen:
                seen.add(id(node))
                stack.extend(node.values() if isinstance(node, dict) else node)
        else:
            yield node


def _first_bool(value: Any) -> bool | None:
    return next((v for v in _scalars(value) if isinstance(v, bool)), None)


class StrictModel(BaseModel):
    """Unknown keys refused, frozen, finite floats in range, no boolean taken as a number."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for key, value in list(data.items()):
                field = cls.model_fields.get(key) if isinstance(key, str) else None
                if field is None or _allows_bool(field.annotation):
                    continue
                bad = _first_bool(value)
                if bad is None:
                    continue
                words = _yaml_words(field.annotation)
                if isinstance(value, bool) and words.get(value):
                    data = {**data, key: words[value]}  # YAML 1.1 read `off` as false
                    continue
                raise ValueError(
                    f"{key}: a boolean ({bad!r}) is not valid here (YAML reads yes, no, on, "
                    "off, true and false as booleans: give a number, or quote a word)"
                )
        return data

    @field_validator("*", mode="after")
    @classmethod
    def _in_range(cls, value: Any) -> Any:
        # after the field's own validation: "1e300" (a string to YAML 1.1) is a number here
        bad = next((v for v in _scalars(value) if out_of_range(v)), None)
        if bad is not None:
            raise PydanticCustomError(
                "out_of_range",
                "{bad} is out of range: an input is {rule} (beyond, products of inputs "
                "overflow float64)",
                {"bad": repr(bad), "rule": MAGNITUDE_RULE},
            )
        return value


def read_text(path: Path, what: str) -> str:
    """The text of a file, or a :class:`ConfigError` naming it (unreadable, not UTF-8 text, or
    longer than :data:`voltarm.safe_yaml.MAX_BYTES`: no input of voltarm is)."""
    from voltarm.safe_yaml import MAX_BYTES

    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise ConfigError(
                f"{what} {str(path)!r} is {size} bytes, more than the {MAX_BYTES} voltarm reads"
            )
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{what} {str(path)!r} is not UTF-8 text (a binary file?): byte {exc.start}"
        ) from exc
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from exc
