"""The tuner, ``voltarm tune``: an Optuna search over controller gains, its trials run in
parallel on Dask distributed.

What it searches: by default the controller's ``kp`` and ``kd`` (log-uniform from a tenth to ten
times the config's values) and ``alpha`` (log-uniform from 1e-3 to 1, or exactly 0: the sampled
range has one more decade below 1e-3 that stands for 0), whichever of them the controller has.
``--param KEY=LOW:HIGH[:log][:zero]`` names the keys and ranges instead (repeatable; any numeric
key of the experiment, e.g. ``controller.kp=10:5000:log``). The config's own values are the first
trial (``study.enqueue_trial``), so the best trial is never worse than the starting config; they
must therefore lie in the ranges. The sampler is Optuna's TPE with a seed (``seed`` plus the
number of trials already in the study, so a resumed study does not repeat its first samples;
multivariate, so that it models kp and kd together; the first 10 trials after the start are
random).
With one worker the search is reproducible; with several, which trials are finished when the
next is asked depends on timing (the sampler's constant liar accounts for those in flight).

The objective of one run (see :class:`Objective`), to minimise::

    (tracking_rms_last_half_m + orientation_weight * orientation_rms_last_half_rad)
        * (1 + saturation_weight * saturation_fraction)

(no orientation term for position tasks). A run whose status is not ``completed`` (``failed``,
``diverged``, ...) or whose metrics are not finite scores :data:`PENALTY` and is recorded with its
status and error; the study goes on.

Robust tuning: with scenarios (``--scenario 'uncertainty.payload_mass=1.0,...'``, repeatable, or
a YAML file of ``name: {key: value}``), every trial runs once per scenario (each run its own Dask
task) and its objective is the worst (default) or the mean of the scenarios' values.

Outputs, in ``<out>/<name>/``:

- ``tuned.yaml``: the starting experiment with the best values written in; runnable with
  ``voltarm run`` (paths are absolute; the ``--set`` overrides of the tuning are part of it,
  the scenarios are not);
- ``trials.csv``: one row per trial: number, the values, objective, status, every metric (per
  scenario when there are several), error;
- ``figures/search.png``: the objective of every trial and the best so far (log scale);
- ``start.yaml``: the starting experiment every trial runs (the config with ``--set`` applied);
- ``study.journal``: Optuna's journal storage. Rerunning with the same ``--out`` and name
  resumes the study up to ``--trials`` trials in all; a different problem (config, ``--set``,
  parameters, scenarios or objective options) is refused. Trials interrupted in flight are
  marked failed in the journal and run again.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import yaml

from voltarm.analysis.metrics import METRICS
from voltarm.config.loader import LoadedConfig, load_config, set_key
from voltarm.errors import ConfigError, TuneError
from voltarm.identity import changed_files, experiment_files, file_digest
from voltarm.safe_yaml import load_yaml
from voltarm.tune_checks import SEED_END, check_options, journal_errors, repair_journal
from voltarm.validation import MAGNITUDE_RULE, out_of_range, read_text

if TYPE_CHECKING:
    import optuna

#: Objective of a run that did not complete, or whose metrics are not finite [m].
PENALTY = 1.0e3

#: Trials the TPE sampler draws at random (after the starting config) before it models them.
STARTUP_TRIALS = 10

#: Name of the study in the journal.
STUDY_NAME = "voltarm-tune"

START = "start.yaml"
TUNED = "tuned.yaml"
TRIALS = "trials.csv"
JOURNAL = "study.journal"
SEARCH_FIGURE = "figures/search.png"

#: Default ranges: factor range around the config's value (log scale) ...
_FACTOR_KEYS = ("controller.kp", "controller.kd")
#: ... and a fixed range plus the choice of exactly 0.
_ALPHA_RANGE = (1.0e-3, 1.0)
#: The largest alpha the default range reaches.
_ALPHA_MAX = 2.0


# --- what is searched ------------------------------------------------------------------------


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
    log-uniform; ``alpha`` also tries 0, and is kept below :data:`_ALPHA_MAX` (an estimator
    whose gain per tick reaches 2 oscillates whatever the plant). Those of the three the
    controller has; an ``alpha`` of 0 searches 1e-3 to 1.

    Raises:
        ConfigError: If the controller has none of them.
    """
    params = _resolved(loaded)["controller"]
    specs = []
    for key in _FACTOR_KEYS:
        value = params.get(key.split(".")[1])
        if isinstance(value, int | float) and not isinstance(value, bool) and value > 0:
            specs.append(ParamSpec(key, value / 10.0, value * 10.0, log=True))
    alpha = params.get("alpha")
    if isinstance(alpha, int | float) and not isinstance(alpha, bool) and alpha >= 0:
        low, high = (alpha / 10.0, min(alpha * 10.0, max(_ALPHA_MAX, alpha))) if alpha > 0 else (
            _ALPHA_RANGE)  # fmt: skip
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


# --- scenarios -------------------------------------------------------------------------------


def _split_top(text: str) -> list[str]:
    """Split at the commas outside brackets and braces."""
    parts, depth, current = [], 0, ""
    for ch in text:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    return [p.strip() for p in parts if p.strip()]


def parse_scenarios(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Scenarios from ``--scenario`` items: ``KEY=VALUE,KEY=VALUE`` (values are YAML; named
    ``s1``, ``s2``, ... in order) or a YAML file of ``name: {key: value}``. None: one scenario,
    ``nominal``, without updates.

    Raises:
        ConfigError: On a malformed item or file, or a repeated name.
    """
    out: dict[str, dict[str, Any]] = {}

    def add(name: str, updates: dict[str, Any], where: str) -> None:
        if name in out:
            raise ConfigError(f"{where}: scenario {name!r} given twice")
        out[name] = updates

    for i, item in enumerate(items, start=1):
        path = Path(item)
        if path.suffix in (".yaml", ".yml"):
            if not path.is_file():
                raise ConfigError(f"--scenario {item!r}: scenario file not found")
            raw = load_yaml(read_text(path, "scenario file"), str(path))
            if not isinstance(raw, dict) or not all(isinstance(v, dict) for v in raw.values()):
                raise ConfigError(
                    f"{path}: a scenario file is a mapping name -> {{key.path: value, ...}}"
                )
            for name, updates in raw.items():
                for key in (name, *updates):
                    if not isinstance(key, str):
                        raise ConfigError(
                            f"{path}: {key!r} is not a name: scenario names and their keys "
                            "are text (quote a number)"
                        )
                add(name, dict(updates), str(path))
            continue
        inline: dict[str, Any] = {}
        for assignment in _split_top(item):
            if "=" not in assignment:
                raise ConfigError(
                    f"--scenario {item!r}: {assignment!r} is not KEY=VALUE "
                    "(a scenario is KEY=VALUE,KEY=VALUE,... or a .yaml file)"
                )
            key, text = assignment.split("=", 1)
            inline[key.strip()] = load_yaml(text, f"--scenario {key.strip()}: {text[:40]!r}")
        add(f"s{i}", inline, f"--scenario {item!r}")
    return out or {"nominal": {}}


# --- the objective ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Objective:
    """How a trial's runs are scored (lower is better).

    Attributes:
        aggregate: Over the scenarios: ``worst`` (the largest value) or ``mean``.
        saturation_weight: ``w`` in ``value * (1 + w * saturation_fraction)``.
        orientation_weight: Metres per radian of orientation error added to the position error
            for pose tasks [m/rad].
        penalty: Value of a run that did not complete or has non-finite metrics.
    """

    aggregate: Literal["worst", "mean"] = "worst"
    saturation_weight: float = 1.0
    orientation_weight: float = 1.0
    penalty: float = PENALTY

    def run_value(self, metrics: Mapping[str, Any]) -> tuple[float, str, str]:
        """The value of one run's summary, with its status and error (``""`` if none)."""
        status = str(metrics.get("status", "failed"))
        if status != "completed":
            return self.penalty, status, str(metrics.get("error", ""))
        terms = {
            "tracking_rms_last_half_m": metrics.get("tracking_rms_last_half_m"),
            "orientation_rms_last_half_rad": metrics.get("orientation_rms_last_half_rad", 0.0),
            "saturation_fraction": metrics.get("saturation_fraction", 0.0),
            # undefined for a run of 0.1 s or less: no command after the start to count
            "voltage_ratio_max_after_100ms": metrics.get("voltage_ratio_max_after_100ms") or 0.0,
        }
        for key, v in terms.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                return self.penalty, "failed", f"metric {key} is {v!r}, not a finite number"
        error = float(terms["tracking_rms_last_half_m"])
        error += self.orientation_weight * float(terms["orientation_rms_last_half_rad"])
        # a command beyond v_max counts, not only the clipped ticks: 431 V asked of a 40 V
        # amplifier is a loop that relies on the clip
        overdrive = max(0.0, float(terms["voltage_ratio_max_after_100ms"]) - 1.0)
        saturation = float(terms["saturation_fraction"]) + overdrive
        value = error * (1.0 + self.saturation_weight * saturation)
        if not math.isfinite(value):
            return self.penalty, "failed", "objective is not finite"
        return min(value, self.penalty), status, ""

    def combine(self, values: Sequence[float]) -> float:
        """The trial's value from its scenarios' values."""
        return max(values) if self.aggregate == "worst" else sum(values) / len(values)

    def describe(self, n_scenarios: int) -> str:
        """One line saying what is minimised."""
        base = (
            f"RMS error 2nd half x (1 + {self.saturation_weight:g} (saturation + overdrive "
            "beyond v_max))"
        )
        if n_scenarios == 1:
            return base
        return f"{base}, {self.aggregate} of {n_scenarios} scenarios"


# --- the study -------------------------------------------------------------------------------


@dataclass
class TuneResult:
    """What a tuning wrote and found.

    Attributes:
        folder: ``<out>/<name>``.
        specs: The searched keys.
        scenarios: Scenario name -> updates.
        start: The config's values (the first trial).
        rows: One per trial, as in ``trials.csv``.
        best: The best trial's row (None if no trial finished).
    """

    folder: Path
    specs: list[ParamSpec]
    scenarios: dict[str, dict[str, Any]]
    start: dict[str, float]
    rows: list[dict[str, Any]] = field(default_factory=list)
    best: dict[str, Any] | None = None
    objective: Objective = Objective()

    @property
    def counts(self) -> dict[str, int]:
        """Trials per status."""
        out: dict[str, int] = {}
        for row in self.rows:
            out[row["status"]] = out.get(row["status"], 0) + 1
        return out


def _journal(path: Path) -> Any:
    """A journal storage in one file, on optuna 3.x and 4+."""
    import optuna

    try:
        from optuna.storages.journal import JournalFileBackend
    except ImportError:  # optuna < 4
        from optuna.storages import JournalFileStorage as JournalFileBackend
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.JournalStorage(JournalFileBackend(str(path)))


def _fingerprint(problem: Mapping[str, Any]) -> str:
    text = json.dumps(problem, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _updates(specs: Sequence[ParamSpec], params: Mapping[str, Any]) -> dict[str, float]:
    """The config values of a trial's Optuna parameters."""
    out = {}
    for spec in specs:
        if spec.key in params:
            out[spec.key] = spec.value_of(float(params[spec.key]))
    return out


def _open_study(
    folder: Path, problem: dict[str, Any], specs: Sequence[ParamSpec], start: dict[str, float],
    seed: int,
) -> optuna.Study:  # fmt: skip
    """Create the study (enqueueing the config's values) or load it (checking it is the same
    problem); mark trials left running by an interrupted session failed and enqueue them again."""
    import optuna
    from optuna.trial import TrialState

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = _journal(folder / JOURNAL)
    study = optuna.create_study(storage=storage, study_name=STUDY_NAME, load_if_exists=True,
                                direction="minimize")  # fmt: skip
    fingerprint = _fingerprint(problem)
    known = study.user_attrs.get("fingerprint")
    if known is None:
        study.set_user_attr("fingerprint", fingerprint)
        study.set_user_attr("problem", json.loads(json.dumps(problem, default=str)))
        if not study.trials:
            fixed: dict[str, Any] = {}
            for spec in specs:
                fixed.update(spec.fixed(start[spec.key]))
            study.enqueue_trial(fixed, user_attrs={"start": True})
    elif known != fingerprint:
        old = study.user_attrs.get("problem", {})
        changed = [k for k in problem if json.dumps(problem[k], sort_keys=True, default=str)
                   != json.dumps(old.get(k), sort_keys=True, default=str)]  # fmt: skip
        if "files" in changed:  # name them: a motor table, a URDF, a mesh edited in place
            names = changed_files(old.get("files"), problem["files"])
            changed[changed.index("files")] = f"the content of {', '.join(names)}"
        raise TuneError(
            f"{folder} holds a tuning of a different problem (changed: "
            f"{', '.join(changed) or 'unknown'}); rerun with the same config, --set, --param, "
            "--scenario and objective options to resume it, or give another --out or --name"
        )
    for trial in study.trials:
        if trial.state == TrialState.RUNNING:
            study.tell(trial.number, state=TrialState.FAIL)
            study.enqueue_trial(dict(trial.params), user_attrs=dict(trial.user_attrs))
    with warnings.catch_warnings():  # multivariate TPE is experimental in optuna < 5
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(
            seed=(seed + len(study.trials)) % SEED_END, n_startup_trials=STARTUP_TRIALS,
            multivariate=True, constant_liar=True,
        )  # fmt: skip
    return optuna.load_study(study_name=STUDY_NAME, storage=storage, sampler=sampler)


def _finished(study: optuna.Study) -> int:
    from optuna.trial import TrialState

    return sum(t.state == TrialState.COMPLETE for t in study.trials)


def _run_trials(
    study: optuna.Study,
    config: str,
    specs: Sequence[ParamSpec],
    scenarios: Mapping[str, Mapping[str, Any]],
    objective: Objective,
    trials: int,
    workers: int | None,
    scheduler: str | None,
    progress: bool,
) -> None:
    """Ask, run on Dask and tell until the study has ``trials`` finished trials, keeping up to
    one trial per worker in flight (all its scenarios at once)."""
    from dask.distributed import as_completed
    from tqdm import tqdm

    from voltarm.cluster import connected
    from voltarm.study import run_point

    done = _finished(study)
    if done >= trials:
        return
    if scheduler is None:
        from voltarm.warmup import compile_before_workers

        compile_before_workers(config, dict(next(iter(scenarios.values()), {})), log=tqdm.write)
    with connected(scheduler, workers) as client:  # sweep's: a bad address is one line
        parallel = workers or (sum(client.nthreads().values()) or 1)
        futures = as_completed()
        owner: dict[Any, tuple[int, str]] = {}
        pending: dict[int, tuple[optuna.Trial, dict[str, float], dict[str, Any]]] = {}
        bar = tqdm(total=trials, initial=done, unit="trial", desc="tune", disable=not progress)

        def launch() -> None:
            trial = study.ask()
            values = {spec.key: spec.suggest(trial) for spec in specs}
            for name, updates in scenarios.items():
                future = client.submit(run_point, config, {**updates, **values}, pure=False)
                owner[future.key] = (trial.number, name)
                futures.add(future)
            pending[trial.number] = (trial, values, {})

        while len(pending) < parallel and done + len(pending) < trials:
            launch()
        for future in futures:
            number, name = owner.pop(future.key)
            trial, values, results = pending[number]
            try:
                results[name] = future.result()
            except Exception as exc:  # e.g. a worker that died; run_point itself never raises
                results[name] = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            if len(results) < len(scenarios):
                continue
            del pending[number]
            _tell(study, trial, values, {n: results[n] for n in scenarios}, objective)
            done += 1
            bar.update(1)
            while len(pending) < parallel and done + len(pending) < trials:
                launch()
        bar.close()


def _tell(
    study: optuna.Study,
    trial: optuna.Trial,
    values: Mapping[str, float],
    results: Mapping[str, dict[str, Any]],
    objective: Objective,
) -> None:
    """Score a trial's runs and tell the study; the runs' metrics go into its user attributes."""
    scored = {name: objective.run_value(m) for name, m in results.items()}
    status = next((s for _, s, _ in scored.values() if s != "completed"), "completed")
    errors = [f"{name}: {e}" if len(scored) > 1 else e for name, (_, _, e) in scored.items() if e]
    volatile = {"started", "pid", "error", "status"}
    metrics = {
        name: {k: v for k, v in m.items() if k not in volatile} for name, m in results.items()
    }
    trial.set_user_attr("values", dict(values))
    trial.set_user_attr("status", status)
    trial.set_user_attr("error", "; ".join(errors))
    trial.set_user_attr("scenario_values", {name: v for name, (v, _, _) in scored.items()})
    trial.set_user_attr("scenario_status", {name: s for name, (_, s, _) in scored.items()})
    trial.set_user_attr("metrics", metrics)
    study.tell(trial, objective.combine([v for v, _, _ in scored.values()]))


# --- outputs ---------------------------------------------------------------------------------


def _rows(
    study: optuna.Study, specs: Sequence[ParamSpec], scenarios: Sequence[str]
) -> list[dict[str, Any]]:
    from optuna.trial import TrialState

    rows = []
    for t in study.trials:
        row: dict[str, Any] = {"number": t.number, **_updates(specs, t.params)}
        if t.state == TrialState.COMPLETE:
            row["value"] = t.value
            row["status"] = t.user_attrs.get("status", "completed")
        else:
            row["value"] = None
            row["status"] = "interrupted" if t.state == TrialState.FAIL else t.state.name.lower()
        row["start"] = bool(t.user_attrs.get("start", False))
        metrics = t.user_attrs.get("metrics", {})
        for name in scenarios:
            prefix = "" if len(scenarios) == 1 else f"{name}."
            if len(scenarios) > 1:
                row[f"{name}.value"] = t.user_attrs.get("scenario_values", {}).get(name)
                row[f"{name}.status"] = t.user_attrs.get("scenario_status", {}).get(name)
            for key, value in metrics.get(name, {}).items():
                row[prefix + key] = value
        row["error"] = t.user_attrs.get("error", "")
        rows.append(row)
    return rows


def _write_csv(path: Path, rows: list[dict[str, Any]], specs: Sequence[ParamSpec],
               scenarios: Sequence[str]) -> None:  # fmt: skip
    columns = ["number", *(s.key for s in specs), "value", "status", "start"]
    for name in scenarios:
        prefix = "" if len(scenarios) == 1 else f"{name}."
        if len(scenarios) > 1:
            columns += [f"{name}.value", f"{name}.status"]
        present = {k for row in rows for k in row}
        columns += [prefix + m for m in METRICS if prefix + m in present]
    columns.append("error")
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def _write_tuned(
    folder: Path,
    raw: dict[str, Any],
    source: Path,
    best: dict[str, Any],
    specs: Sequence[ParamSpec],
    objective: Objective,
    n_scen: int,
) -> None:
    tuned = copy.deepcopy(raw)
    for spec in specs:
        set_key(tuned, spec.key, best[spec.key])
    head = [
        f"# Tuned by voltarm tune from {source} (trial {best['number']} of the study in this",
        f"# folder): objective {best['value']:.6g}, {objective.describe(n_scen)}.",
        "# " + ", ".join(f"{s.key} = {best[s.key]:.6g}" for s in specs),
    ]
    text = "\n".join(head) + "\n" + yaml.safe_dump(tuned, sort_keys=False)
    tmp = folder / f".{TUNED}.partial"
    tmp.write_text(text)
    tmp.replace(folder / TUNED)


def format_result(result: TuneResult) -> str:
    """The short table printed at the end: each key's start, best and range, and the values."""
    counts = result.counts
    n = len(result.rows)
    lines = [f"{n} trials: " + ", ".join(f"{c} {s}" for s, c in sorted(counts.items()))]
    lines.append(f"objective: {result.objective.describe(len(result.scenarios))}")
    if result.best is None:
        return "\n".join([*lines, "no trial completed"])
    width = max(len(s.key) for s in result.specs)
    lines.append(f"  {'key':<{width}}  {'start':>11}  {'best':>11}  range")
    for spec in result.specs:
        lines.append(
            f"  {spec.key:<{width}}  {result.start[spec.key]:>11.5g}  "
            f"{result.best[spec.key]:>11.5g}  {spec.text.split('=', 1)[1]}"
        )
    first = next((r for r in result.rows if r["start"] and r["value"] is not None), None)
    if first is not None:
        lines.append(
            f"start value {first['value']:.5g} (trial {first['number']}, {first['status']})"
        )
    best = result.best
    lines.append(f"best value  {best['value']:.5g} (trial {best['number']}, {best['status']})")
    return "\n".join(lines)


def tune(
    config: str | Path,
    out: str | Path,
    trials: int,
    params: Sequence[str] = (),
    overrides: Sequence[str] = (),
    scenarios: Sequence[str] = (),
    name: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    seed: int = 0,
    objective: Objective = Objective(),
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> TuneResult:
    """Tune (or resume tuning) an experiment's gains; write ``tuned.yaml``, ``trials.csv`` and
    ``figures/search.png`` in ``<out>/<name>``.

    Args:
        config: The experiment YAML.
        out: Parent folder of the tuning's folder.
        trials: Finished trials the study should have in all (a resumed study runs the rest).
        params: ``KEY=LOW:HIGH[:log][:zero]`` specs; default :func:`default_params`.
        overrides: ``KEY.PATH=VALUE`` applied to the config (part of every trial and of
            ``tuned.yaml``).
        scenarios: ``--scenario`` items (see :func:`parse_scenarios`).
        name: The folder's name; default the experiment's name.
        workers: Worker processes of the local Dask cluster (default: the machine's cores), or
            trials in flight on ``scheduler`` (default: its threads).
        scheduler: Address of an existing Dask scheduler.
        seed: Seed of the TPE sampler.
        objective: How trials are scored.
        progress: Show a progress bar.
        log: Called with a line of progress information (e.g. ``print``).

    Raises:
        ConfigError: On an invalid config, parameter spec or scenario.
        TuneError: If the folder holds a study of a different problem.
    """
    if trials < 1:
        raise ConfigError(f"--trials must be at least 1 (got {trials})")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers must be at least 1 (got {workers})")
    if objective.aggregate not in ("worst", "mean"):
        raise ConfigError(f"aggregate {objective.aggregate!r}: valid are 'worst' and 'mean'")
    check_options(seed, {"--saturation-weight": objective.saturation_weight,
                         "--orientation-weight": objective.orientation_weight})  # fmt: skip
    loaded = load_config(config, overrides)
    specs = [ParamSpec.parse(p) for p in params] if params else default_params(loaded)
    start = check_params(loaded, specs)
    scen = parse_scenarios(scenarios)
    files = experiment_files(loaded)  # what the trials read, by content (the study's identity)
    for scen_name, updates in scen.items():
        try:
            files.update(experiment_files(load_config(config, overrides,
                                                      updates={**updates, **start})))  # fmt: skip
        except ConfigError as exc:
            raise ConfigError(f"scenario {scen_name}: {exc}") from exc
    files.update({item: file_digest(Path(item)) for item in scenarios
                  if Path(item).suffix in (".yaml", ".yml")})  # fmt: skip
    from voltarm.runs import check_parent
    from voltarm.study_folder import open_study_folder
    from voltarm.validation import check_name

    name = check_name(name or loaded.name, "tune name")
    folder = open_study_folder(check_parent(out), name, "tune", JOURNAL)
    problem = {
        "config": loaded.raw,
        "params": [s.text for s in specs],
        "scenarios": scen,
        "objective": asdict(objective),
        "files": files,
    }
    repair_journal(folder / JOURNAL)
    with journal_errors(folder / JOURNAL):
        study = _open_study(folder, problem, specs, start, seed)
    start_file = folder / START  # written after the check that this is the folder's problem
    text = yaml.safe_dump(loaded.raw, sort_keys=False)
    if not start_file.is_file() or start_file.read_text() != text:
        start_file.write_text(text)
    if log is not None:
        done = _finished(study)
        todo = max(trials - done, 0)
        runs = f"{len(scen)} run{'s' if len(scen) > 1 else ''} each"
        log(f"tune {folder}: {done} trials done, {todo} to run ({runs})")
    _run_trials(study, str(start_file.resolve()), specs, scen, objective, trials, workers,
                scheduler, progress)  # fmt: skip
    rows = _rows(study, specs, list(scen))
    _write_csv(folder / TRIALS, rows, specs, list(scen))
    from voltarm.analysis.plots import plot_search

    plot_search(rows, folder / SEARCH_FIGURE, f"Search, {folder.name}")
    finished = [r for r in rows if r["value"] is not None and r["status"] == "completed"]
    best = min(finished, key=lambda r: (r["value"], r["number"])) if finished else None
    if best is not None:
        _write_tuned(folder, loaded.raw, loaded.path.resolve(), best, specs, objective, len(scen))
    return TuneResult(folder, list(specs), scen, start, rows, best, objective)


def failure_summary(result: TuneResult) -> str:
    """Why no trial completed: the most frequent status and its most frequent error."""
    from collections import Counter

    statuses = Counter(r["status"] for r in result.rows)
    status, count = statuses.most_common(1)[0] if statuses else ("none", 0)
    errors = Counter(r.get("error") or "" for r in result.rows if r["status"] == status)
    error = errors.most_common(1)[0][0] if errors else ""
    return (
        f"no trial of {len(result.rows)} completed ({count} {status}"
        + (f"; most often: {error}" if error else "")
        + "); no tuned.yaml written: try other ranges (--param), or look at the config with "
        "voltarm check"
    )
