"""The keys of an experiment that hold paths, found in the schema, and their resolution.

A key holds a path when the schema types it :data:`~voltarm.config.schema.ConfigPath` (alone, in
a list, or as a member of a union such as ``motors: ConfigPath | MotorTable``). Before
validation, :func:`resolve_paths` walks the raw mapping along the models' annotations and makes
every such value absolute: ``~`` expanded, a relative path joined to the config file's folder and
resolved (a symbolic link that loops is refused, :func:`voltarm.paths.resolved`). A new path key
in the schema is resolved without a change here.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from voltarm.config.schema import RelativeToConfig
from voltarm.paths import resolved


def _is_path(annotation: Any, metadata: Iterable[Any] = ()) -> bool:
    """Whether the annotation (with its field's metadata) is a :data:`ConfigPath`."""
    if any(isinstance(m, RelativeToConfig) for m in metadata):
        return True
    if typing.get_origin(annotation) is typing.Annotated:
        base, *meta = typing.get_args(annotation)
        return _is_path(base, meta)
    return False


def _strip(annotation: Any) -> Any:
    """The annotation without an ``Annotated`` wrapper that is not a path's."""
    while typing.get_origin(annotation) is typing.Annotated and not _is_path(annotation):
        annotation = typing.get_args(annotation)[0]
    return annotation


def _members(annotation: Any) -> tuple[Any, ...]:
    """The members of a union (the annotation itself when it is not one)."""
    annotation = _strip(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return tuple(m for arg in typing.get_args(annotation) for m in _members(arg))
    return (annotation,)


def _is_model(annotation: Any) -> typing.TypeGuard[type[BaseModel]]:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _fits(model: type[BaseModel], value: dict[Any, Any]) -> bool:
    """Whether a mapping may be this member of a union: its ``type`` tag, when the model has
    one, names the model."""
    field = model.model_fields.get("type")
    if field is None or typing.get_origin(field.annotation) is not typing.Literal:
        return True
    return value.get("type") in typing.get_args(field.annotation)


def _resolve_one(value: Any, base: Path) -> Any:
    if isinstance(value, str) and value:
        p = Path(value).expanduser()
        return str(p if p.is_absolute() else resolved(base / p, "path"))
    return value


def _resolve_value(value: Any, annotation: Any, metadata: Iterable[Any], base: Path) -> Any:
    """``value`` with the paths the annotation declares in it made absolute (the value
    itself, not walked, where the annotation declares none)."""
    if _is_path(annotation, metadata):
        return _resolve_one(value, base)
    if next(_keys_in(annotation, metadata, ""), None) is None:
        return value
    for member in _members(annotation):
        if _is_path(member):
            if isinstance(value, str):
                return _resolve_one(value, base)
            continue
        origin = typing.get_origin(member)
        if origin is list and isinstance(value, list):
            (item,) = typing.get_args(member) or (Any,)
            return [_resolve_value(v, item, (), base) for v in value]
        if origin is dict and isinstance(value, dict):
            _, item = typing.get_args(member) or (Any, Any)
            return {k: _resolve_value(v, item, (), base) for k, v in value.items()}
        if _is_model(member) and isinstance(value, dict) and _fits(member, value):
            resolve_paths(value, member, base)
    return value


def resolve_paths(raw: dict[str, Any], model: type[BaseModel], base: Path) -> None:
    """Make absolute, in place, every value of ``raw`` that ``model`` types as a path.

    Args:
        raw: The mapping of one section, before validation.
        model: The section's model.
        base: The config file's folder.

    Raises:
        ConfigError: If a path is a symbolic link that loops, or cannot be resolved.
    """
    for name, field in model.model_fields.items():
        if name in raw:
            raw[name] = _resolve_value(raw[name], field.annotation, field.metadata, base)


def path_keys(model: type[BaseModel]) -> tuple[str, ...]:
    """The dotted keys under ``model`` that hold paths, in the schema's order.

    A list of paths ends with ``[]`` (``robot.package_dirs[]``), a key inside a list of sections
    has ``[]`` after the list's name, one inside a mapping ``.*``; a key that holds a path or a
    section (``motors``) is listed with the paths of the section (``motors.file``).
    """
    return tuple(dict.fromkeys(_keys(model, "")))


def _keys(model: type[BaseModel], prefix: str) -> Iterator[str]:
    for name, field in model.model_fields.items():
        yield from _keys_in(field.annotation, field.metadata, f"{prefix}{name}")


def _keys_in(annotation: Any, metadata: Iterable[Any], key: str) -> Iterator[str]:
    if _is_path(annotation, metadata):
        yield key
        return
    for member in _members(annotation):
        if _is_path(member):
            yield key
        elif typing.get_origin(member) is list:
            for item in typing.get_args(member):
                yield from _keys_in(item, (), f"{key}[]")
        elif typing.get_origin(member) is dict:
            for item in typing.get_args(member)[1:]:
                yield from _keys_in(item, (), f"{key}.*")
        elif _is_model(member):
            yield from _keys(member, f"{key}.")
