"""The YAML specs of ``voltarm compare`` and ``voltarm sweep``.

Every run of a study is an experiment config plus ``{"dotted.key": value}`` updates (a key may
also name a whole section, as ``--set controller={...}`` does); paths in a spec are relative to
the spec file.

Compare::

    name: compare_scara
    scenarios:                       # name -> {config: file, set: {key: value}}
      sim1: {config: scara_sim1.yaml}
      sim2: {config: scara_sim2.yaml}
    common: {uncertainty.payload_mass: 1.0}
    variants:                        # name -> updates applied on top of the scenario
      paper: {}
      task_pd: {controller: {type: task_pd, jacobian_scale: 0.8}}

Sweep::

    name: sweep_scara_jacobian
    config: scara_sim1.yaml
    common: {duration: 12.0}
    grid:                            # every combination ...
      controller.jacobian_scale: [0.4, 0.8, 1.2, 1.6]
      controller.alpha: [0.0, 0.285]
    # ... or: random: {samples: 20, seed: 0, ranges: {controller.alpha: [0.0, 0.5]}}
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any, TypeVar

from pydantic import Field, ValidationError, field_validator, model_validator

from voltarm.errors import ConfigError
from voltarm.safe_yaml import load_yaml
from voltarm.studies.points import MAX_POINTS, grid_size
from voltarm.validation import StrictModel, check_name, read_text


class _Spec(StrictModel):
    """Unknown keys refused, numbers finite, names that are names."""

    @field_validator("name", check_fields=False)
    @classmethod
    def _name(cls, value: str) -> str:
        try:
            return check_name(value, "study name")
        except ConfigError as exc:
            raise ValueError(str(exc)) from None


class Scenario(_Spec):
    """One scenario: an experiment file and updates of its keys."""

    config: Path
    set: dict[str, Any] = {}


class CompareSpec(_Spec):
    """Variants (controllers or settings) on scenarios; every pair is one run."""

    name: str
    scenarios: dict[str, Scenario]
    common: dict[str, Any] = {}
    variants: dict[str, dict[str, Any]]

    @model_validator(mode="after")
    def _some(self) -> CompareSpec:
        if not self.scenarios:
            raise ValueError("scenarios: give at least one scenario")
        if not self.variants:
            raise ValueError("variants: give at least one variant (e.g. paper: {})")
        for what in (*self.scenarios, *self.variants):
            check_name(what, "scenario or variant name")
        return self


class RandomSample(_Spec):
    """A seeded uniform sample of ``samples`` points in the given ranges."""

    samples: int = Field(gt=0, le=MAX_POINTS)
    seed: int = Field(default=0, ge=0, lt=2**63)
    ranges: dict[str, tuple[float, float]]

    @model_validator(mode="after")
    def _ranges(self) -> RandomSample:
        if not self.ranges:
            raise ValueError("ranges: give at least one key and its [low, high]")
        for key, (low, high) in self.ranges.items():
            if not low <= high:
                raise ValueError(f"ranges.{key}: [{low:g}, {high:g}] is reversed: give [low, high]")
        return self


class SweepSpec(_Spec):
    """A grid or a random sample over config keys of one experiment."""

    name: str
    config: Path
    common: dict[str, Any] = {}
    grid: dict[str, list[Any]] = {}
    random: RandomSample | None = None

    @model_validator(mode="after")
    def _grid(self) -> SweepSpec:
        for key, values in self.grid.items():
            if not values:
                raise ValueError(f"grid.{key}: no values: give a list of at least one value")
            counts = Counter(json.dumps(v, sort_keys=True, default=str) for v in values)
            twice = sorted(t for t, c in counts.items() if c > 1)
            if twice:
                raise ValueError(f"grid.{key}: value {twice[0]} appears more than once")
        size = grid_size(self.grid)
        if size > MAX_POINTS:
            lengths = " x ".join(str(len(v)) for v in self.grid.values())
            raise ValueError(
                f"grid: {lengths} = {size:.3g} points, more than the {MAX_POINTS} a sweep may "
                "have (each point is a run and a file); sweep fewer values, or sample the "
                "space with random: {samples: N, ranges: ...}"
            )
        return self


SpecT = TypeVar("SpecT", CompareSpec, SweepSpec)


def read_spec(path: Path, model: type[SpecT]) -> SpecT:
    """The spec in the YAML file ``path``, validated by ``model``.

    Raises:
        ConfigError: A missing file, or the first key the model refuses, in one line.
    """
    if not path.is_file():
        raise ConfigError(f"study spec not found: {str(path)!r}")
    raw = load_yaml(read_text(path, "study spec"), str(path))
    try:
        spec = model.model_validate(raw)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        msg = str(first["msg"]).removeprefix("Value error, ")
        raise ConfigError(f"{path}: {where + ': ' if where else ''}{msg}") from exc
    return spec
