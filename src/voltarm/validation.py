"""Validation shared by every input model: finite numbers, strict booleans, names that are names.

:class:`StrictModel` is the base of every pydantic model that reads user input (experiment
sections, controller parameters, study specs): unknown keys are refused, values are frozen, no
float may be NaN or infinite (``allow_inf_nan=False``), and a boolean is never taken as a number
(``sampling_period: true`` is refused, not read as 1 s).

:func:`check_name` is the one rule for the names that become folders (runs, compares, sweeps,
tunings): a name stays inside ``--out``.
"""

from __future__ import annotations

import re
import types
import typing
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, model_validator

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


def _has_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    if isinstance(value, list | tuple):
        return any(_has_bool(v) for v in value)
    if isinstance(value, dict):
        return any(_has_bool(v) for v in value.values())
    return False


class StrictModel(BaseModel):
    """Unknown keys refused, frozen, finite floats, no boolean taken as a number."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for key, value in list(data.items()):
                field = cls.model_fields.get(key) if isinstance(key, str) else None
                if field is None or not _has_bool(value) or _allows_bool(field.annotation):
                    continue
                words = _yaml_words(field.annotation)
                if isinstance(value, bool) and words.get(value):
                    data = {**data, key: words[value]}  # YAML 1.1 read `off` as false
                    continue
                raise ValueError(
                    f"{key}: a boolean ({value!r}) is not valid here (YAML reads yes, no, on, "
                    "off, true and false as booleans: give a number, or quote a word)"
                )
        return data


def read_text(path: Path, what: str) -> str:
    """The text of a file, or a :class:`ConfigError` naming it (unreadable, not UTF-8 text)."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{what} {str(path)!r} is not UTF-8 text (a binary file?): byte {exc.start}"
        ) from exc
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from exc
