"""Loading a YAML experiment: overrides, relative paths, validation with the key's full path."""

from __future__ import annotations

import copy
import types
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from voltarm.config.bounds import check_bounds
from voltarm.config.config_paths import resolve_paths
from voltarm.config.motors import file_as_base
from voltarm.config.schema import ControllerSection, ExperimentConfig
from voltarm.control import ControllerParams, controller_spec
from voltarm.errors import ConfigError
from voltarm.safe_yaml import load_yaml
from voltarm.validation import read_text


@dataclass(frozen=True)
class LoadedConfig:
    """A validated experiment and where it came from.

    Attributes:
        config: The experiment, with every path made absolute.
        controller: The validated parameters of its controller.
        path: The YAML file.
        raw: The mapping that was validated (after overrides and path resolution).
    """

    config: ExperimentConfig
    controller: ControllerParams
    path: Path
    raw: dict[str, Any]

    @property
    def name(self) -> str:
        """The experiment's name: ``name:`` or the file's stem."""
        return self.config.name or self.path.stem

    @property
    def robot_label(self) -> str:
        """The arm as the config names it (``robot.name``, or the URDF file's stem), not the
        ``<robot name>`` inside the URDF (e.g. ``UF_ROBOT`` for an xArm)."""
        sec = self.config.robot
        if sec.name:
            return sec.name
        return sec.urdf.stem if sec.urdf is not None else ""


def _loc_path(loc: Sequence[int | str]) -> str:
    parts: list[str] = []
    previous: int | str | None = None
    for item in loc:
        # Drop the tag pydantic puts after a discriminated union (trajectory.circle.radius).
        tagged = previous == "trajectory" or (
            isinstance(previous, int) and bool(parts) and parts[0] == "disturbance"
        )
        if tagged and isinstance(item, str):
            previous = None
            continue
        parts.append(f"[{item}]" if isinstance(item, int) else str(item))
        previous = item
    return ".".join(parts).replace(".[", "[")


def _unwrap(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (through Optional, list, unions)."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType, list):
        out: list[type[BaseModel]] = []
        for arg in typing.get_args(annotation):
            out.extend(_unwrap(arg))
        return out
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return []


def _valid_keys(model: type[BaseModel], loc: Sequence[int | str]) -> list[str]:
    """Field names of the section that holds the last element of ``loc``."""
    models = [model]
    for item in loc[:-1]:
        if isinstance(item, int):
            continue
        fields = [m.model_fields[item] for m in models if item in m.model_fields]
        if fields:
            models = [sub for f in fields for sub in _unwrap(f.annotation)]
        else:  # the tag of a discriminated union: keep the member it names
            models = [
                m
                for m in models
                if "type" in m.model_fields
                and item in typing.get_args(m.model_fields["type"].annotation)
            ]
        if not models:
            return []
    keys: list[str] = []
    for m in models:
        keys.extend(k for k in m.model_fields if k not in keys)
    return keys


def _model_names(model: type[BaseModel], seen: set[str] | None = None) -> set[str]:
    """The class names of a model and of every section under it."""
    seen = set() if seen is None else seen
    if model.__name__ not in seen:
        seen.add(model.__name__)
        for f in model.model_fields.values():
            for sub in _unwrap(f.annotation):
                _model_names(sub, seen)
    return seen


_TYPE_TAGS = {"float", "int", "str", "bool", "list", "dict", "none", "bytes", "tuple", "set"}


def _drop_union_tags(loc: Sequence[int | str], model: type[BaseModel]) -> tuple[int | str, ...]:
    """``loc`` without the union members pydantic names in it (``MotorTable``, ``float``,
    ``list[float]``, ``lax-or-strict[...]``): internals, not keys of the experiment."""
    names = _model_names(model)
    return tuple(
        item
        for item in loc
        if not (
            isinstance(item, str)
            and (item in names or item in _TYPE_TAGS or any(c in item for c in "[](),-"))
        )
    )


def _format(exc: ValidationError, model: type[BaseModel], prefix: str = "") -> str:
    found: dict[str, list[str]] = {}  # path -> messages (several: the members of a union)
    got_of: dict[str, str] = {}
    direct: list[str] = []
    for err in exc.errors():
        raw_loc = tuple(err["loc"])
        loc = _drop_union_tags(raw_loc, model)
        path = _loc_path(loc)
        if prefix:
            path = f"{prefix}.{path}" if path else prefix
        if err["type"] == "extra_forbidden":
            valid = _valid_keys(model, loc)
            hint = f" (valid keys: {', '.join(valid)})" if valid else ""
            found.setdefault(path, []).append(f"unknown key{hint}")
        elif err["type"] == "missing":
            found.setdefault(path, []).append("required key is missing")
        else:
            got = err.get("input")
            msg = str(err["msg"]).removeprefix("Value error, ")
            if err["type"] == "value_error" and isinstance(got, dict):
                direct.append(f"{path}.{msg}" if path else msg)  # the message names its key
                continue
            got_of[path] = repr(got) if not isinstance(got, dict | list) else type(got).__name__
            found.setdefault(path, []).append(msg)
    # A union reports every member: where one member failed deeper (motors.r of an inline
    # table), the shallower failures of the others (motors: not a path) are noise.
    paths = [p for p in found if not any(q != p and q.startswith(p + ".") for q in found)]
    lines = list(direct)
    for path in paths:
        msg = " / ".join(dict.fromkeys(found[path]))
        lines.append(f"{path}: {msg}" + (f" (got {got_of[path]})" if path in got_of else ""))
    return "; ".join(dict.fromkeys(lines))


def _set_override(raw: dict[str, Any], assignment: str) -> None:
    if "=" not in assignment:
        raise ConfigError(f"--set {assignment!r}: expected KEY.PATH=VALUE")
    key, text = assignment.split("=", 1)
    parts = [p for p in key.strip().split(".") if p]
    if not parts:
        raise ConfigError(f"--set {assignment!r}: empty key")
    value = load_yaml(text, f"--set {key}: value {text[:40]!r}")
    file_as_base(raw, parts)
    node: Any = raw
    for i, part in enumerate(parts[:-1]):
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
            continue
        if not isinstance(node, dict):
            raise ConfigError(f"--set {key}: {'.'.join(parts[: i + 1])} is not a section")
        if node.get(part) is None:  # missing or null: a new section
            node[part] = {}
        node = node[part]
    last = parts[-1]
    if isinstance(node, list) and last.isdigit() and int(last) < len(node):
        node[int(last)] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ConfigError(f"--set {key}: {'.'.join(parts[:-1])} is not a section")


#: The keys of ``robot:`` that belong to one arm, dropped when ``--set`` switches the arm.
_ARM_KEYS = ("end_effector", "locked_joints", "initial", "package_dirs")


def _switch_robot(raw: dict[str, Any], overrides: Sequence[str]) -> None:
    """``--set robot.urdf=FILE`` on a config with ``robot.name`` (or the reverse) switches the
    arm: the other source and the keys of the previous arm (task frame, locked joints, initial
    state, package folders) are dropped, unless the same ``--set`` list gives them again."""
    robot = raw.get("robot")
    if not isinstance(robot, dict):
        return
    keys = {a.split("=", 1)[0].strip() for a in overrides if "=" in a}
    for source, other in (("urdf", "name"), ("name", "urdf")):
        if f"robot.{source}" not in keys or robot.get(other) is None:
            continue
        value = next(a.split("=", 1)[1] for a in reversed(overrides)
                     if a.split("=", 1)[0].strip() == f"robot.{source}")  # fmt: skip
        if value.strip() in ("", "null", "~"):
            continue
        robot.pop(other, None)
        for key in _ARM_KEYS:
            if not any(k == f"robot.{key}" or k.startswith(f"robot.{key}.") for k in keys):
                robot.pop(key, None)


def _switch_controller(raw: dict[str, Any], overrides: Sequence[str]) -> None:
    """``--set controller.type=NAME`` naming another controller than the file's replaces the
    section, as a compare variant's ``controller: {type: NAME}`` does: the file's keys were its
    own controller's. The ``controller.*`` keys of the same ``--set`` list are set on the new
    section."""
    section = raw.get("controller")
    if not isinstance(section, dict):
        return
    values = [a.split("=", 1)[1] for a in overrides
              if "=" in a and a.split("=", 1)[0].strip() == "controller.type"]  # fmt: skip
    if not values:
        return
    named = load_yaml(values[-1], f"--set controller.type: value {values[-1][:40]!r}")
    if named != section.get("type", ControllerSection.model_fields["type"].default):
        raw["controller"] = {}


def set_key(raw: dict[str, Any], key: str, value: Any) -> None:
    """Set ``a.b.c`` in a nested mapping (creating sections), as ``--set`` does.

    Raises:
        ConfigError: If the path goes through something that is not a section.
    """
    node: Any = raw
    parts = [p for p in str(key).split(".") if p]
    if not parts:
        raise ConfigError(f"{key!r}: an empty key; give a dotted path such as controller.kp")
    file_as_base(raw, parts)
    for i, part in enumerate(parts[:-1]):
        if not isinstance(node, dict):
            raise ConfigError(f"{key}: {'.'.join(parts[:i])} is not a section")
        node = node.setdefault(part, {})
    if not isinstance(node, dict):
        raise ConfigError(f"{key}: {'.'.join(parts[:-1])} is not a section")
    # a copy: a later key of the same updates (controller.kp after controller: {...}) must not
    # write into the caller's mapping (a study's variant, reused for every point)
    node[parts[-1]] = copy.deepcopy(value)


def load_config(
    path: str | Path, overrides: Sequence[str] = (), updates: dict[str, Any] | None = None
) -> LoadedConfig:
    """Read, override, resolve and validate an experiment.

    Args:
        path: The YAML file.
        overrides: ``KEY.PATH=VALUE`` assignments applied before validation (values are YAML).
        updates: ``{"key.path": value}`` applied after the overrides (studies use these).

    Returns:
        The validated experiment.

    Raises:
        ConfigError: On a missing file, invalid YAML, an unknown key or a wrong type; the message
            names the file and the key's full path.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file not found: {str(path)!r}")
    raw = load_yaml(read_text(path, "config file"), str(path))
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: an experiment must be a mapping of sections")
    _switch_robot(raw, overrides)
    _switch_controller(raw, overrides)
    for assignment in overrides:
        _set_override(raw, assignment)
    for key, value in (updates or {}).items():
        set_key(raw, key, value)
    resolve_paths(raw, ExperimentConfig, path.resolve().parent)
    try:
        config = ExperimentConfig.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(f"{path}: {_format(exc, ExperimentConfig)}") from exc
    try:
        check_bounds(config)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
    spec = controller_spec(config.controller.type)
    params_raw = config.controller_params()
    try:
        params = spec.params.model_validate(params_raw)
    except ValidationError as exc:
        msg = _format(exc, spec.params, prefix="controller")
        raise ConfigError(f"{path}: {msg}") from exc
    return LoadedConfig(config, params, path, raw)
