"""The configuration reference (``docs/config.md``), rendered from the pydantic schema.

Every section of :class:`~voltarm.config.schema.ExperimentConfig` and the parameter model of every
registered controller (:data:`voltarm.control.CONTROLLERS`) becomes a table of its keys with the
type, the default and the description. The description of a key is, in this order of preference,
the field's ``description``, its entry in the model's ``Attributes:`` docstring section, and the
comment at the end of its line in the model's source (where the schema states units).

Rewrite the committed page with::

    python -m voltarm.config.reference docs/config.md

(without an argument it prints the page); ``tests/test_docs.py`` fails when the page and the
schema disagree.
"""

from __future__ import annotations

import inspect
import io
import re
import sys
import tokenize
import types
import typing
from collections.abc import Iterator
from enum import Enum
from pathlib import Path
from typing import Any

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from voltarm.config.schema import ExperimentConfig

#: The command that rewrites the committed page (quoted by the test that compares them).
COMMAND = "python -m voltarm.config.reference docs/config.md"

_HEADER = """\
# Configuration reference

<!-- Generated from the pydantic schema by `{command}`; do not edit by hand.
     tests/test_docs.py fails when this page and the schema disagree. -->

An experiment is one YAML file validated by `voltarm.config.schema.ExperimentConfig`
(`src/voltarm/config/schema.py`). Every section refuses unknown keys. Units are SI; a key whose
default is *required* must be given. The `controller` section takes the keys of the controller
its `type` names (see [Controllers](#controllers)). The physics behind the keys is in
[model.md](model.md), [loop.md](loop.md) and [controller.md](controller.md); the gains of a new
arm in [gains.md](gains.md).

Every number is finite, never a boolean, and {magnitude} (beyond,
products of inputs overflow float64); a motor table's entries lie in {motor_low:g} to
{motor_high:g} (SI). Keys are checked against the run too (`src/voltarm/config/bounds.py`): a
sensor delay shorter than the run, a record step no longer than it, a circle period or a
pulse-train period of at least 2 `sampling_period`, a sine no faster than 1 / (2
`sampling_period`), moves and waypoint intervals of at least one `sampling_period`, one segment
duration per move and one time per waypoint. The file itself is read with limits: no duplicate
keys, no nesting deeper than {depth}, no more than {nodes} nodes with its aliases expanded, at
most {size} characters.
"""

#: Descriptions of the keys whose models do not describe them (no field description, docstring
#: entry or line comment), by dotted path. The generator refuses a path the schema does not have,
#: so a renamed key fails the test instead of keeping a stale line.
NOTES: dict[str, str] = {
    "name": "Name of the run (its directory under `outputs.dir`); default: the config file's name.",
    "description": "Free text stored with the results.",
    "seed": "Seed of every random draw of the run (noise disturbances, sensor noise, `ready`).",
    "robot": "Which arm.",
    "motors": "A motor table file (relative to the config file) or an inline table; default: "
    "the reference motor on every joint with the gear sized from the URDF's effort limit.",
    "task": "What the controller tracks.",
    "controller": "The controller and its parameters.",
    "trajectory": "The desired task path, by its `type`.",
    "disturbance": "Disturbance voltages `phi` in the armature circuits, summed.",
    "uncertainty": "How the plant differs from the controller's model.",
    "integration": "Plant integration between the ticks.",
    "monitor": "Checks before, during and after the run.",
    "outputs": "What the run writes.",
    "robot.urdf": "URDF file, relative to the config file.",
    "robot.name": "An example-robot-data arm by name (`voltarm robots` lists them).",
    "robot.package_dirs": "Where `package://` meshes of the URDF are looked up; a mesh outside "
    "the URDF's folder and these is refused.",
    "robot.end_effector": "The task frame (required with `urdf`; a named arm has its own).",
    "robot.locked_joints": "Joints removed from the model, held at the given value.",
    "robot.initial": "The state at t = 0.",
    "robot.initial.q": "Joint positions at t = 0, or `neutral` or `ready`.",
    "robot.initial.ik_seed": "Start of the inverse kinematics of the path's first point.",
    "task.type": "`position`: the task frame's origin; `pose`: origin and orientation (6-D).",
    "task.axes": "The tracked position axes, a subset of `xyz` (a pose task tracks all three).",
    "controller.type": "A registered controller (see [Controllers](#controllers)).",
    "trajectory.relative": "Shift the path so that it starts where the tool is at t = 0.",
    "trajectory.type": "The variant.",
    "trajectory.plane": "The plane of the circle (`u`, `w` its axes).",
    "trajectory.direction": "1 counter-clockwise in the plane, -1 clockwise.",
    "disturbance.type": "The variant.",
    "disturbance.motors": "The motors whose circuits it enters: `all`, or a list of joint names.",
    "disturbance.seed@noise": "Seed of this noise; default derived from the experiment's `seed`.",
    "uncertainty.link_mass_scale": "Factor on every link's mass and inertia in the plant.",
    "uncertainty.sensor": "The sensor between plant and controller.",
    "uncertainty.sensor.delay_ticks": "Measurement delay in whole ticks.",
    "integration.method": "The integrator; RK4 is the only one (the key is not read).",
    "integration.substeps": "RK4 steps per sampling period, or `auto`: the fewest that keep "
    "every mode of the plant at the start (each armature's `R/L`, the eigenvalues of the "
    "plant's Jacobian) at `h |lambda| <= 0.5`, well inside RK4's stability region. A number "
    "that is unstable for the motor table is refused before the run, naming the joint, its "
    "`L/R` and the smallest stable value.",
    "integration.step": "Or the RK4 step; it must divide the sampling period.",
    "integration.backend": "The plant: `compiled` (numba kernels; refused, naming the joint, when "
    "they do not cover one), `pinocchio` (the reference, from Python), or `auto`: compiled when "
    "it can, else Pinocchio, saying why in one line.",
    "monitor.joint_limits": "Stop the run when a joint leaves its position limits.",
    "monitor.check_path": "Check before the run that the path is reachable.",
    "monitor.path_samples": "Instants of the path checked before the run.",
    "monitor.stability_check": "What `voltarm run` does with a loop predicted unstable.",
    "outputs.dir": "Directory of the runs, relative to the config file.",
    "outputs.figures": "Write the figures.",
    "outputs.figure_format": "File format of the figures: `png`, `pdf` or `svg`, or a list of "
    "them (each figure once per format).",
    "outputs.figure_titles": "`plain`: what each figure shows; `run`: and the run's name; "
    "`none`: no titles.",
    "outputs.error_axis": "Vertical axis of the error figures (in mm): `linear` or `log`.",
    "outputs.playback": "Write the 3-D playback (HTML).",
    "controller.membership.center": "`c`: N at `-c`, P at `+c`, in the input's unit.",
    "controller.membership.width": "`sigma`, the Gaussian width, in the input's unit.",
}


# --- descriptions ---------------------------------------------------------------------------


def _docstring_parts(cls: type) -> tuple[str, dict[str, str]]:
    """The class docstring without its ``Attributes:`` section, and that section by name."""
    doc = inspect.cleandoc(cls.__dict__.get("__doc__") or "")
    lines = doc.splitlines()
    intro: list[str] = []
    attrs: dict[str, str] = {}
    current: str | None = None
    in_attrs = False
    for line in lines:
        if line.strip() == "Attributes:":
            in_attrs = True
            continue
        if not in_attrs:
            intro.append(line)
            continue
        match = re.match(r"^    (\w+): (.*)$", line)
        if match:
            current = match.group(1)
            attrs[current] = match.group(2).strip()
        elif current is not None and line.startswith("        "):
            attrs[current] += " " + line.strip()
        elif line.strip():
            in_attrs = False
            intro.append(line)
    return "\n".join(intro).strip(), attrs


def _line_comments(cls: type) -> dict[str, str]:
    """``name: ... # comment`` in the class body, by field name."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    comments: dict[str, str] = {}
    line_name: dict[int, str] = {}
    for number, text in enumerate(source.splitlines(), start=1):
        match = re.match(r"^    (\w+)\s*:", text)
        if match:
            line_name[number] = match.group(1)
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT and tok.start[0] in line_name:
            comment = tok.string.lstrip("#").strip()
            if not comment.startswith(("noqa", "type:", "fmt:")):
                comments[line_name[tok.start[0]]] = comment
    return comments


def _markdown(text: str) -> str:
    """Docstring markup to markdown: ``x`` and :role:`x` to `x`; table pipes escaped."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text)
    text = text.replace("``", "`")
    return text.replace("|", "\\|")


def _description(model: type[BaseModel], name: str, field: FieldInfo, keys: list[str]) -> str:
    parts: list[str] = []
    for cls in model.__mro__:
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)):
            continue
        if name not in inspect.get_annotations(cls):
            continue
        if field.description:
            parts.append(field.description)
        else:
            _, attrs = _docstring_parts(cls)
            if name in attrs:
                parts.append(attrs[name])
        comment = _line_comments(cls).get(name)
        if not parts:
            for key in keys:
                if key in NOTES:
                    _USED.add(key)
                    parts.append(NOTES[key])
                    break
        if comment:
            parts.append(comment)
        break
    return _markdown(" ".join(parts))


_USED: set[str] = set()


# --- types and defaults ---------------------------------------------------------------------

_CONSTRAINTS = (
    (annotated_types.Gt, "gt", "> {}"),
    (annotated_types.Ge, "ge", ">= {}"),
    (annotated_types.Lt, "lt", "< {}"),
    (annotated_types.Le, "le", "<= {}"),
    (annotated_types.MinLen, "min_length", "length >= {}"),
    (annotated_types.MaxLen, "max_length", "length <= {}"),
)


def _constraints(metadata: list[Any]) -> list[str]:
    out: list[str] = []
    for item in metadata:
        for kind, attr, fmt in _CONSTRAINTS:
            if isinstance(item, kind):
                out.append(fmt.format(getattr(item, attr)))
        if isinstance(item, FieldInfo):
            out.extend(_constraints(list(item.metadata)))
    min_len = [c for c in out if c.startswith("length >=")]
    max_len = [c for c in out if c.startswith("length <=")]
    if min_len and max_len and min_len[0][10:] == max_len[0][10:]:
        out = [c for c in out if not c.startswith("length")] + [f"length {min_len[0][10:]}"]
    return out


def _yaml(value: Any) -> str:
    if value is None:
        return "null"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, Enum):
        return _yaml(value.value)
    if isinstance(value, str):
        return f"'{value}'" if value == "" else value
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_yaml(v)}" for k, v in value.items()) + "}"
    return str(value)


def _type(annotation: Any, metadata: list[Any] | None = None) -> str:
    """A readable type: ``float > 0``, ``list[float]``, ``'a' | 'b'``, section names."""
    text = _type_inner(annotation)
    extra = _constraints(metadata or [])
    return f"{text} ({', '.join(extra)})" if extra else text


def _type_inner(annotation: Any) -> str:
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Annotated:
        base, *meta = args
        return _type(base, meta)
    if origin is typing.Literal:
        return " \\| ".join(_yaml(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " \\| ".join(_type_inner(a) for a in args)
    if origin in (list, tuple):
        return f"list[{', '.join(_type_inner(a) for a in args)}]"
    if origin is dict:
        return f"map[{', '.join(_type_inner(a) for a in args)}]"
    if annotation is type(None):
        return "null"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return _variant_name(annotation) or "section"
    if annotation is Path:
        return "path"
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation)


def _default(field: FieldInfo) -> str:
    if field.is_required():
        return "*required*"
    value = field.get_default(call_default_factory=True)
    if isinstance(value, BaseModel):
        dumped = value.model_dump(mode="json")
        flat = all(not isinstance(v, dict | list) for v in dumped.values())
        return f"`{_yaml(dumped)}`" if flat and len(dumped) <= 3 else "see below"
    return f"`{_yaml(value)}`"


# --- walking the models ---------------------------------------------------------------------


def _submodels(annotation: Any) -> list[type[BaseModel]]:
    """The section models inside an annotation (unions, lists, Annotated)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        for model in _submodels(arg):
            if model not in out:
                out.append(model)
    return out


def _variant_name(model: type[BaseModel]) -> str | None:
    """The ``type`` literal of a discriminated union's member."""
    field = model.model_fields.get("type")
    if field is None or typing.get_origin(field.annotation) is not typing.Literal:
        return None
    args = typing.get_args(field.annotation)
    return str(args[0]) if len(args) == 1 else None


def _table(model: type[BaseModel], prefix: str, variant: str | None, skip: tuple[str, ...] = ()
           ) -> list[str]:  # fmt: skip
    rows = ["| key | type | default | description |", "|---|---|---|---|"]
    for name, field in model.model_fields.items():
        if name in skip:
            continue
        # a variant's key by its list's path (``disturbance.motors``, or one variant's
        # ``disturbance.seed@noise``), never by its bare name, which would take the description
        # of a top-level key of the same name (``motors``)
        keys = [f"{prefix}.{name}" if prefix else name]
        if variant is not None:
            keys.insert(0, f"{prefix}.{name}@{variant}")
        kind = _type(field.annotation, list(field.metadata))
        text = _description(model, name, field, keys)
        rows.append(f"| `{name}` | {kind} | {_default(field)} | {text} |")
    return rows


def _section(model: type[BaseModel], path: str, level: int, variant: str | None = None
             ) -> Iterator[str]:  # fmt: skip
    """A schema section, then its subsections (the controller's keys come in `_controllers`)."""
    intro, _ = _docstring_parts(model)
    yield f"{'#' * level} `{path}`" if path else f"{'#' * level} Top level"
    yield ""
    if intro:
        yield _markdown(" ".join(intro.split()))
        yield ""
    prefix = re.sub(r"\[[^]]*\]", "", path)
    yield from _table(model, prefix, variant)
    yield ""
    if path == "controller":
        return
    for name, field in model.model_fields.items():
        is_list = typing.get_origin(field.annotation) is list
        for sub in _submodels(field.annotation):
            sub_variant = _variant_name(sub)
            sub_path = f"{path}.{name}" if path else name
            if sub_variant is not None:
                sub_path += f"[type: {sub_variant}]"
            elif is_list:
                sub_path += "[]"
            yield from _section(sub, sub_path, level + 1 if path else 2, sub_variant)


def model_section(model: type[BaseModel], path: str, level: int) -> Iterator[str]:
    """A model's key table and those of its nested models, headed ``path``, as this page renders
    a section of the experiment (for other generated pages: ``docs/studies.md``)."""
    yield from _section(model, path, level)


def _nested(model: type[BaseModel], path: str, prefix: str, level: int) -> Iterator[str]:
    """A controller's parameter model and its nested models (one section per model)."""
    yield from _table(model, prefix, None)
    yield ""
    groups: dict[type[BaseModel], list[str]] = {}
    for name, field in model.model_fields.items():
        for sub in _submodels(field.annotation):
            groups.setdefault(sub, []).append(name)
    for sub, names in groups.items():
        label = names[0] if len(names) == 1 else "{" + ", ".join(names) + "}"
        sub_path = f"{path}.{label}"
        intro, _ = _docstring_parts(sub)
        yield f"{'#' * level} `{sub_path}`"
        yield ""
        if intro:
            yield _markdown(" ".join(intro.split()))
            yield ""
        sub_prefix = f"{prefix}.{names[0]}" if len(names) == 1 else prefix
        yield from _nested(sub, sub_path, sub_prefix, min(level + 1, 6))


def _controllers() -> Iterator[str]:
    from voltarm.control import CONTROLLERS

    default = ExperimentConfig.model_fields["controller"].get_default()
    first = str(default.type)
    names = [first, *sorted(n for n in CONTROLLERS if n != first)]
    yield "## Controllers"
    yield ""
    yield (
        "The keys of `controller` besides `type`, per registered controller "
        f"(`voltarm.control.CONTROLLERS`); the default type is `{first}`, the paper's law "
        "([controller.md](controller.md))."
    )
    yield ""
    for name in names:
        spec = CONTROLLERS[name]
        yield f"### `controller.type: {name}`"
        yield ""
        summary = " ".join(filter(None, [spec.summary, _docstring_parts(spec.params)[0]]))
        if summary:
            yield _markdown(" ".join(summary.split()))
            yield ""
        prefix = "controller" if name == first else name
        yield from _nested(spec.params, "controller", prefix, 4)


def render() -> str:
    """The whole reference page as markdown.

    Raises:
        ValueError: If a key of :data:`NOTES` is not in the schema any more.
    """
    _USED.clear()
    from voltarm.actuators.dc_motor import PARAMETER_RANGE
    from voltarm.safe_yaml import MAX_BYTES, MAX_DEPTH, MAX_NODES
    from voltarm.validation import MAGNITUDE_RULE

    lines = [
        _HEADER.format(
            command=COMMAND, magnitude=MAGNITUDE_RULE, motor_low=PARAMETER_RANGE[0],
            motor_high=PARAMETER_RANGE[1], depth=MAX_DEPTH, nodes=MAX_NODES, size=MAX_BYTES,
        )
    ]  # fmt: skip
    lines.extend(_section(ExperimentConfig, "", 2))
    lines.extend(_controllers())
    stale = sorted(set(NOTES) - _USED)
    if stale:
        raise ValueError(f"NOTES describe keys the schema does not have: {', '.join(stale)}")
    text = "\n".join(lines)
    return text.rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    """Print the page, or write it to the file given as the only argument."""
    args = sys.argv[1:] if argv is None else argv
    text = render()
    if args:
        Path(args[0]).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
