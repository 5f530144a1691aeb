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
    record_every: 1                  # each run's record: every tick it recorded (the default)

Sweep::

    name: sweep_scara_jacobian
    config: scara_sim1.yaml
    common: {duration: 12.0}
    grid:                            # every combination ...
      controller.jacobian_scale: [0.4, 0.8, 1.2, 1.6]
      controller.alpha: [0.0, 0.285]
    # ... or: random: {samples: 20, seed: 0, ranges: {controller.alpha: [0.0, 0.5]}}
    record_every: 50                 # each point's signals at every 50th tick (0: none)

Monte Carlo (a sweep with ``samples:``, beside or instead of a grid; ``variants:`` as in a
comparison, each run on the same drawn samples)::

    name: montecarlo_scara
    config: scara_sim1.yaml
    variants: {paper: {}, task_pd: {controller: {type: task_pd, jacobian_scale: 0.8}}}
    samples:
      n: 256                         # samples per variant (and grid point)
      seed: 0
      method: sobol                  # or random (numpy's Generator)
      keys:                          # key -> one distribution
        uncertainty.payload_mass: {uniform: [0.0, 2.0]}        # [lo, hi]
        uncertainty.link_mass_scale: {normal: [1.0, 0.1]}      # [mean, sd]
        uncertainty.motor_scale.R: {loguniform: [0.8, 1.25]}   # [lo, hi], 0 < lo
        controller.premise: {choice: [auto, joint]}            # equally likely
    success: {metric: tracking_max_last_half_m, below: 1.0e-3} # and status completed
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any, Literal, TypeVar

from pydantic import Field, ValidationError, field_validator, model_validator

from voltarm.errors import ConfigError
from voltarm.safe_yaml import load_yaml
from voltarm.studies.point_records import DEFAULT_EVERY
from voltarm.studies.points import MAX_POINTS, grid_size
from voltarm.studies.samples import DISTRIBUTIONS, SAMPLE, Method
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

    config: Path  # the experiment YAML, relative to the spec file
    set: dict[str, Any] = {}  # dotted key -> value, applied to the experiment


class CompareSpec(_Spec):
    """Variants (controllers or settings) on scenarios; every pair is one run."""

    name: str  # the study's name: its folder is <out>/<name>_<date-time>
    scenarios: dict[str, Scenario]  # name -> an experiment and its updates
    common: dict[str, Any] = {}  # dotted key -> value, applied to every run
    variants: dict[str, dict[str, Any]]  # name -> updates on top of each scenario
    #: Each run's record keeps every this many-th tick (1: every tick the run recorded).
    record_every: int = Field(default=1, ge=1)  # each run's record: every this many-th tick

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

    samples: int = Field(gt=0, le=MAX_POINTS)  # points drawn
    seed: int = Field(default=0, ge=0, lt=2**63)  # numpy's Generator's seed
    ranges: dict[str, tuple[float, float]]  # dotted key -> [low, high], drawn uniformly

    @model_validator(mode="after")
    def _ranges(self) -> RandomSample:
        if not self.ranges:
            raise ValueError("ranges: give at least one key and its [low, high]")
        for key, (low, high) in self.ranges.items():
            if not low <= high:
                raise ValueError(f"ranges.{key}: [{low:g}, {high:g}] is reversed: give [low, high]")
        return self


def _finite(value: Any) -> bool:
    return (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value))  # fmt: skip


def _distribution(raw: Any) -> tuple[str, tuple[Any, ...]]:
    """``(kind, args)`` of one key's ``{kind: args}``; a ValueError says what is wrong."""
    valid = "; ".join(f"{k}: {v}" for k, v in DISTRIBUTIONS.items())
    if not isinstance(raw, dict) or len(raw) != 1:
        raise ValueError(f"give one distribution, e.g. {{uniform: [0.0, 2.0]}} ({valid})")
    ((kind, args),) = raw.items()
    if kind not in DISTRIBUTIONS:
        raise ValueError(f"unknown distribution {kind!r}; valid: {', '.join(DISTRIBUTIONS)}")
    if not isinstance(args, list | tuple):
        raise ValueError(f"{kind}: give {DISTRIBUTIONS[kind]} (got {args!r})")
    if kind == "choice":
        if not args:
            raise ValueError("choice: no values: give a list of at least one value")
        counts = Counter(json.dumps(v, sort_keys=True, default=str) for v in args)
        twice = sorted(t for t, c in counts.items() if c > 1)
        if twice:
            raise ValueError(f"choice: value {twice[0]} appears more than once")
        return kind, tuple(args)
    if len(args) != 2 or not all(_finite(a) for a in args):
        raise ValueError(f"{kind}: give two finite numbers, {DISTRIBUTIONS[kind]} (got {args!r})")
    a, b = float(args[0]), float(args[1])
    if kind == "normal" and not b > 0:
        raise ValueError(f"normal: [mean, sd] needs sd > 0 (got sd = {b:g})")
    if kind in ("uniform", "loguniform") and not a < b:
        raise ValueError(f"{kind}: [lo, hi] needs lo < hi (got [{a:g}, {b:g}])")
    if kind == "loguniform" and not a > 0:
        raise ValueError(f"loguniform: [lo, hi] needs 0 < lo (got lo = {a:g})")
    return kind, (a, b)


class Distribution(_Spec):
    """One key's distribution, written ``{kind: args}`` (see :data:`DISTRIBUTIONS`)."""

    kind: Literal["uniform", "normal", "loguniform", "choice"]  # the key of {kind: args}
    args: tuple[Any, ...]  # its value: the arguments listed below

    @model_validator(mode="before")
    @classmethod
    def _parse(cls, raw: Any) -> Any:
        if isinstance(raw, Distribution):
            return raw
        kind, args = _distribution(raw)
        return {"kind": kind, "args": args}

    def representative(self) -> list[tuple[Any, str]]:
        """The values a study checks before it draws, each with what it is: the middle and
        bounds of a uniform or log-uniform, a normal's mean, every value of a choice."""
        if self.kind == "choice":
            return [(v, "a value of its choice") for v in self.args]
        a, b = self.args
        if self.kind == "normal":
            return [(a, "its mean")]
        middle = (a + b) / 2 if self.kind == "uniform" else math.sqrt(a * b)
        return [(middle, "its middle"), (a, "its low bound"), (b, "its high bound")]


class SampleSpec(_Spec):
    """``n`` samples of ``keys``' distributions, seeded (a Monte Carlo study)."""

    n: int = Field(ge=1, le=MAX_POINTS)  # samples per variant (and grid point)
    seed: int = Field(default=0, ge=0, lt=2**63)  # the draw's seed
    method: Method = "random"  # numpy's Generator, or scipy's scrambled Sobol' sequence
    keys: dict[str, Distribution]  # dotted key -> one distribution, {kind: args}

    @model_validator(mode="after")
    def _keys(self) -> SampleSpec:
        if not self.keys:
            raise ValueError("keys: give at least one key and its distribution")
        return self

    def distributions(self) -> dict[str, tuple[str, tuple[Any, ...]]]:
        """Key -> ``(kind, args)``, for :class:`~voltarm.studies.samples.SamplePoints`."""
        return {k: (d.kind, d.args) for k, d in self.keys.items()}


class Success(_Spec):
    """What a successful sample is: status ``completed`` and ``metric`` below (or above) a
    bound."""

    metric: str  # a metric of summary.json, e.g. tracking_max_last_half_m
    below: float | None = None  # success: the metric below this
    above: float | None = None  # or above this (give one of the two)

    @model_validator(mode="after")
    def _bound(self) -> Success:
        from voltarm.analysis.metrics import METRICS

        if self.metric not in METRICS:
            raise ValueError(f"metric: unknown metric {self.metric!r}; valid: {', '.join(METRICS)}")
        if (self.below is None) == (self.above is None):
            raise ValueError("give one bound: below: VALUE or above: VALUE")
        return self

    def holds(self, row: dict[str, Any]) -> bool:
        """Whether a study's row is a success."""
        value: Any = row.get(self.metric)
        if row.get("status") != "completed" or not _finite(value):
            return False
        if self.below is not None:
            return bool(value < self.below)
        return bool(self.above is not None and value > self.above)

    def text(self) -> str:
        """``tracking_max_last_half_m < 0.001``."""
        op, bound = ("<", self.below) if self.below is not None else (">", self.above)
        return f"status completed and {self.metric} {op} {bound:g}"


#: The columns a study adds to its points: a variant's name and a sample's index.
VARIANT = "variant"
RESERVED = (VARIANT, SAMPLE)


class SweepSpec(_Spec):
    """A grid, a random sample or a Monte Carlo study over config keys of one experiment."""

    name: str  # the study's name: its folder is <out>/<name>
    config: Path  # the experiment YAML, relative to the spec file
    common: dict[str, Any] = {}  # dotted key -> value, applied to every point
    variants: dict[str, dict[str, Any]] = {}  # with samples: name -> updates, on the same samples
    grid: dict[str, list[Any]] = {}  # dotted key -> values: every combination is a point
    random: RandomSample | None = None  # or a seeded uniform sample
    samples: SampleSpec | None = None  # a Monte Carlo study's draws
    success: Success | None = None  # with samples: what a successful sample is
    #: Each point keeps its signals at every this many-th tick (0: no record), at most
    #: :data:`~voltarm.studies.point_records.MAX_ROWS` rows.
    record_every: int = Field(default=DEFAULT_EVERY, ge=0)  # each point's record (0: none)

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
        return self._study()

    def _study(self) -> SweepSpec:
        for name in self.variants:
            check_name(name, "variant name")
        if self.samples is None:
            if self.success is not None:
                raise ValueError("success: a success criterion needs samples: {n: N, keys: ...}")
            if self.variants:
                raise ValueError("variants: a sweep's variants need samples: (a grid may vary "
                                 "the controller section itself)")  # fmt: skip
            return self
        if self.random is not None:
            raise ValueError("a sweep has either random or samples, not both")
        keys = [*self.samples.keys, *self.grid]
        for key in keys:
            if key in RESERVED:
                raise ValueError(f"samples.keys.{key}: {key!r} names a column of the study; "
                                 "it is no config key")  # fmt: skip
        both = sorted(set(self.samples.keys) & set(self.grid))
        if both:
            raise ValueError(f"samples.keys.{both[0]}: also a grid key; give it in one of them")
        size = self.samples.n * max(1, len(self.variants)) * grid_size(self.grid)
        if size > MAX_POINTS:
            raise ValueError(
                f"samples: {self.samples.n} samples x {max(1, len(self.variants))} variants x "
                f"{grid_size(self.grid)} grid points = {size:.3g} runs, more than the "
                f"{MAX_POINTS} a study may have"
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
