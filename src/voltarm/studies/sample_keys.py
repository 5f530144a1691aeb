"""A Monte Carlo study's drawn keys checked before any folder or run.

A key that is no key of the experiment (``uncertainty.payload_mas``, ``controller.kpp``,
``uncertainty.motor_scale.Q``), or a distribution whose values the experiment refuses (a
uniform payload from -1 kg), would make every sample fail, or some, and the study report a
probability of success that says nothing about the controller. Each variant is built with
every drawn key at its representative values (:meth:`~voltarm.studies.spec.Distribution.
representative`: a uniform's middle and bounds, a normal's mean, each value of a choice), a few
builds in all; when one does not build, the key that does not alone is named in one line.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from voltarm.errors import ConfigError, VoltarmError
from voltarm.studies.spec import SweepSpec


def _builds(config: str, updates: Mapping[str, Any]) -> VoltarmError | None:
    """The error building the experiment with ``updates`` raises, or None."""
    from voltarm.config import load_config
    from voltarm.experiment import Experiment

    try:
        Experiment.build(load_config(config, updates=dict(updates)))
    except VoltarmError as exc:
        return exc
    return None


def check_sampled_keys(config: str, spec: SweepSpec, where: Path) -> None:
    """Refuse drawn keys the experiment does not take (see the module's docstring).

    Args:
        config: The base config file.
        spec: A sweep spec with ``samples``.
        where: The spec file, for the messages.

    Raises:
        ConfigError: ``<spec>: samples.keys.<key>: <value> (<which>) does not build: <why>``,
            or ``variants.<name>: does not build: <why>``.
    """
    if spec.samples is None:
        return
    reps = {k: d.representative() for k, d in spec.samples.keys.items()}
    rounds = max(len(v) for v in reps.values())
    first_grid = {k: v[0] for k, v in spec.grid.items()}
    for name, variant in (spec.variants or {"": {}}).items():
        base = {**spec.common, **variant, **first_grid}
        of = f" with variant {name}" if name else ""
        for r in range(rounds):
            values = {k: v[r % len(v)] for k, v in reps.items()}
            error = _builds(config, {**base, **{k: v for k, (v, _) in values.items()}})
            if error is None:
                continue
            if name and _builds(config, base) is not None:
                raise ConfigError(f"{where}: variants.{name}: does not build: {error}")
            for key, (value, what) in values.items():
                alone = _builds(config, {**base, key: value})
                if alone is None:
                    continue
                if "unknown" in str(alone):
                    raise ConfigError(f"{where}: samples.keys.{key}: not a key of the "
                                      f"experiment{of}: {alone}")  # fmt: skip
                raise ConfigError(f"{where}: samples.keys.{key}: {value!r} ({what}) does "
                                  f"not build{of}: {alone}")  # fmt: skip
            raise ConfigError(
                f"{where}: samples.keys: the drawn values together do not build{of}: {error}"
            )
