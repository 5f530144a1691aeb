"""What ``voltarm tune`` searches: the keys and their ranges (:class:`ParamSpec`).

By default the controller's ``kp`` and ``kd`` (log-uniform from a tenth to ten times the values
the config resolves to; with ``gains: auto``, the rule's) and ``alpha`` (log-uniform from a tenth
to ten times its value, at most :data:`ALPHA_MAX` unless it is larger already, and also exactly
0; an ``alpha`` of 0 searches 1e-3 to 1), whichever of them the controller has
(:func:`default_params`). ``--param KEY=LOW:HIGH[:log][:zero]`` names the keys and ranges
instead (any numeric key of the experiment, e.g. ``controller.kp=10:5000:log``). The config's
own values are the first trial, so they must lie in the ranges (:func:`check_params`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from voltarm.config.loader import LoadedConfig
from voltarm.errors import ConfigError
from voltarm.validation import MAGNITUDE_RULE, out_of_range

if TYPE_CHECKING:
    import optuna

#: Default ranges: factor range around the config's value (log scale) ...
FACTOR_KEYS = ("controller.kp", "controller.kd")
#: ... and a fixed range plus the choice of exactly 0 (an alpha of 0) ...
ALPHA_RANGE = (1.0e-3, 1.0)
#: ... and the largest alpha the default range reaches.
ALPHA_MAX = 2.0


@dataclass(frozen=True)
class ParamSpec:
    """One searched key and its range.

    Attributes:
        key: Dotted key of the experiment, e.g. ``controller.kp``.
        low: Lower end of the range.
        high: Upper end of the range.
        log: Sample log-uniformly (needs ``low > 0``).
        zero: Also try exactly 0: the sampled range extends below ``low`` (by a decade on a
            log scale, by a tenth of the width otherwise) and a value there stands for 0; so
            the sampler sees one continuous parameter.
    """

    key: str
    low: float
    high: float
    log: bool = False
    zero: bool = False

    @classmethod
    def parse(cls, text: str) -> ParamSpec:
        """Parse ``KEY=LOW:HIGH[:log][:zero]``.

        Raises:
            ConfigError: If the text is not of that form or the range is empty or reversed.
        """
        form = "expected KEY=LOW:HIGH[:log][:zero], e.g. controller.kp=10:5000:log"
        if "=" not in text:
            raise ConfigError(f"--param {text!r}: {form}")
        key, rest = (s.strip() for s in text.split("=", 1))
        parts = [p.strip() for p in rest.split(":")]
        if not key or len(parts) < 2:
            raise ConfigError(f"--param {text!r}: {form}")
        try:
            low, high = float(parts[0]), float(parts[1])
        except ValueError:
            raise ConfigError(f"--param {text!r}: LOW and HIGH must be numbers; {form}") from None
        flags = parts[2:]
        unknown = [f for f in flags if f not in ("log", "zero")]
        if unknown:
            raise ConfigError(f"--param {text!r}: unknown option {unknown[0]!r} (valid: log, zero)")
        spec = cls(key, low, high, "log" in flags, "zero" in flags)
        spec.check(f"--param {text!r}")
        return spec

    def check(self, where: str) -> None:
        """Refuse an empty, reversed or non-finite range, or a log range through 0."""
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            raise ConfigError(f"{where}: the range must be finite")
        if out_of_range(self.low) or out_of_range(self.high):
            raise ConfigError(f"{where}: LOW and HIGH must be {MAGNITUDE_RULE}, as every input")
        if not self.low < self.high:
            raise ConfigError(
                f"{where}: LOW must be below HIGH (got {self.low:g} to {self.high:g})"
            )
        if self.log and self.low <= 0:
            raise ConfigError(
                f"{where}: a log range needs LOW > 0 (got {self.low:g}); add :zero to also try 0"
            )
        if self.zero and self.low <= 0:
            raise ConfigError(
                f"{where}: :zero needs LOW > 0 (got {self.low:g}): 0 is tried besides the range"
            )

    @property
    def text(self) -> str:
        """The spec as ``--param`` takes it."""
        flags = (":log" if self.log else "") + (":zero" if self.zero else "")
        return f"{self.key}={self.low:g}:{self.high:g}{flags}"

    @property
    def search_low(self) -> float:
        """Lower end of the range the sampler draws from (below ``low`` stands for 0)."""
        if not self.zero:
            return self.low
        return self.low / 10.0 if self.log else self.low - (self.high - self.low) / 10.0

    def value_of(self, sampled: float) -> float:
        """The config value of a sampled value."""
        return 0.0 if self.zero and sampled < self.low else float(sampled)

    def contains(self, value: float) -> bool:
        """Whether the search can produce ``value``."""
        return (self.zero and value == 0.0) or self.low <= value <= self.high

    def suggest(self, trial: optuna.Trial) -> float:
        """Ask the trial for this key's value."""
        sampled = trial.suggest_float(self.key, self.search_low, self.high, log=self.log)
        return self.value_of(sampled)

    def fixed(self, value: float) -> dict[str, Any]:
        """The Optuna parameters of a trial that gives this key ``value``."""
        if not (self.zero and value == 0.0):
            return {self.key: value}
        lo, hi = self.search_low, self.low  # the middle of the part that stands for 0
        return {self.key: math.sqrt(lo * hi) if self.log else 0.5 * (lo + hi)}


def _resolved(loaded: LoadedConfig) -> dict[str, Any]:
    """The experiment as it would run (defaults filled in, ``gains: auto`` resolved)."""
    from voltarm.experiment import Experiment

    return Experiment.build(loaded).resolved_config()


def current_value(loaded: LoadedConfig, key: str, where: str = "--param") -> float:
    """The experiment's value of a numeric dotted key.

    Raises:
        ConfigError: If there is no such key, or its value is not a number.
    """
    node: Any = _resolved(loaded)
    parts = key.split(".")
    for i, part in enumerate(parts):
        if not isinstance(node, dict) or part not in node:
            section = ".".join(parts[:i]) or "the experiment"
            valid = ", ".join(node) if isinstance(node, dict) else ""
            hint = f"; valid keys in {section}: {valid}" if valid else ""
            ctrl = (
                f" (controller {loaded.config.controller.type})" if parts[0] == "controller" else ""
            )
            raise ConfigError(f"{where} {key}: no such key in {loaded.path}{ctrl}{hint}")
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, int | float):
        raise ConfigError(
            f"{where} {key}: its value {node!r} is not a number; only numeric keys can be tuned"
        )
    return float(node)


def default_params(loaded: LoadedConfig) -> list[ParamSpec]:
    """``kp``, ``kd`` and ``alpha`` from a tenth to ten times their values as the experiment
    resolves them (with ``gains: auto``, the rule's values: the search is centred on them),
    log-uniform; ``alpha`` also tries 0, and is kept below :data:`ALPHA_MAX` (an estimator
    whose gain per tick reaches 2 oscillates whatever the plant). Those of the three the
    controller has; an ``alpha`` of 0 searches 1e-3 to 1.

    Raises:
        ConfigError: If the controller has none of them.
    """
    params = _resolved(loaded)["controller"]
    specs = []
    for key in FACTOR_KEYS:
        value = params.get(key.split(".")[1])
        if isinstance(value, int | float) and not isinstance(value, bool) and value > 0:
            specs.append(ParamSpec(key, value / 10.0, value * 10.0, log=True))
    alpha = params.get("alpha")
    if isinstance(alpha, int | float) and not isinstance(alpha, bool) and alpha >= 0:
        low, high = (alpha / 10.0, min(alpha * 10.0, max(ALPHA_MAX, alpha))) if alpha > 0 else (
            ALPHA_RANGE)  # fmt: skip
        specs.append(ParamSpec("controller.alpha", low, high, True, True))
    if not specs:
        raise ConfigError(
            f"{loaded.path}: controller {loaded.config.controller.type!r} has none of kp, kd, "
            "alpha as a positive number; name the keys to tune with --param KEY=LOW:HIGH[:log]"
        )
    return specs


def check_params(loaded: LoadedConfig, specs: Sequence[ParamSpec]) -> dict[str, float]:
    """Check that every key exists, is numeric, appears once and that its range holds the
    config's value (the first trial); return the config's values.

    Raises:
        ConfigError: On an unknown or non-numeric key, a repeated key, or a value out of range.
    """
    start: dict[str, float] = {}
    for spec in specs:
        if spec.key in start:
            raise ConfigError(f"--param {spec.key}: given twice")
        value = current_value(loaded, spec.key)
        if not spec.contains(value):
            raise ConfigError(
                f"--param {spec.text}: the config's value {value:g} is outside the range; the "
                "config's values are the first trial, so widen the range to hold it"
                + (" (or add :zero)" if value == 0 else "")
            )
        start[spec.key] = value
    return start


def config_values(specs: Sequence[ParamSpec], params: Mapping[str, Any]) -> dict[str, float]:
    """The config values of a trial's Optuna parameters."""
    out = {}
    for spec in specs:
        if spec.key in params:
            out[spec.key] = spec.value_of(float(params[spec.key]))
    return out
