"""The tuner, ``voltarm tune``: an Optuna search over controller gains, its trials run in
parallel on Dask distributed.

What it searches (:mod:`voltarm.studies.tune_space`): by default the controller's ``kp``,
``kd`` and ``alpha`` around the values the config resolves to, or the keys and ranges of
``--param KEY=LOW:HIGH[:log][:zero]``. The config's own values are the first trial, so the best
trial is never worse than the starting config. The sampler is Optuna's TPE with a seed (``seed``
plus the number of trials already in the study, so a resumed study does not repeat its first
samples; multivariate, so that it models kp and kd together; the first 10 trials after the start
are random), driven ask-and-tell from this process in batches of ``batch`` trials (default 4)
told in the order they were asked (:mod:`voltarm.studies.tune_trials`): the same seed and batch
give the same trials and the same best trial with any number of workers.

How a trial is scored: :mod:`voltarm.studies.tune_objective`. Robust tuning: with scenarios
(``--scenario 'uncertainty.payload_mass=1.0,...'``, repeatable, or a YAML file of
``name: {key: value}``: :mod:`voltarm.studies.tune_scenarios`), every trial runs once per
scenario (each run its own Dask task) and its objective is the worst (default) or the mean of
the scenarios' values.

Outputs, in ``<out>/<name>/`` (:mod:`voltarm.studies.tune_outputs`):

- ``tuned.yaml``: the starting experiment with the best values written in; runnable with
  ``voltarm run`` (paths are absolute; the ``--set`` overrides of the tuning are part of it,
  the scenarios are not);
- ``trials.csv``: one row per trial: number, the values, objective, status, every metric (per
  scenario when there are several), error;
- ``figures/search.png``: the objective of every trial and the best so far (log scale);
- ``start.yaml``: the starting experiment every trial runs (the config with ``--set`` applied);
- ``study.journal``: Optuna's journal storage (:mod:`voltarm.studies.tune_journal`). Rerunning
  with the same ``--out`` and name resumes the study up to ``--trials`` trials in all; a
  different problem (config, ``--set``, parameters, scenarios, objective options, or the content
  of a file the trials read) is refused. Trials interrupted in flight are marked failed in the
  journal and run again.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import yaml

from voltarm.cli_args import SEED_END
from voltarm.config.loader import LoadedConfig, load_config
from voltarm.errors import ConfigError
from voltarm.studies.identity import experiment_files, file_digest
from voltarm.studies.tune_journal import (
    JOURNAL,
    finished,
    journal_errors,
    open_study,
    repair_journal,
)
from voltarm.studies.tune_objective import Objective
from voltarm.studies.tune_outputs import TuneResult, write_outputs
from voltarm.studies.tune_scenarios import parse_scenarios
from voltarm.studies.tune_space import ParamSpec, check_params, default_params
from voltarm.studies.tune_trials import BATCH, run_trials

START = "start.yaml"

#: The objective of a tuning that names none.
DEFAULT_OBJECTIVE = Objective()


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
    objective: Objective = DEFAULT_OBJECTIVE,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
    batch: int = BATCH,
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
        batch: Trials asked of the sampler at a time, run in parallel and told in the order
            they were asked before the next are asked; it, not ``workers``, shapes the search
            (a batch smaller than the workers leaves some idle).

    Raises:
        ConfigError: On an invalid config, parameter spec or scenario.
        TuneError: If the folder holds a study of a different problem.
    """
    from voltarm.runs import check_parent
    from voltarm.studies.folder import open_study_folder
    from voltarm.validation import check_name

    check_options(trials, workers, seed, objective, batch)
    loaded = load_config(config, overrides)
    specs = [ParamSpec.parse(p) for p in params] if params else default_params(loaded)
    start = check_params(loaded, specs)
    scen = parse_scenarios(scenarios)
    files = _trial_files(config, overrides, loaded, scen, start, scenarios)
    name = check_name(name or loaded.name, "tune name")
    folder = open_study_folder(check_parent(out), name, "tune", JOURNAL)
    problem = {
        "config": loaded.raw,
        "params": [s.text for s in specs],
        "scenarios": scen,
        "objective": asdict(objective),
        "files": files,
    }
    first: dict[str, Any] = {}
    for spec in specs:
        first.update(spec.fixed(start[spec.key]))
    repair_journal(folder / JOURNAL)
    with journal_errors(folder / JOURNAL):
        study = open_study(folder, problem, first, seed)
    start_file = _write_start(folder, loaded)  # after the check that this is the folder's problem
    if log is not None:
        done = finished(study)
        runs = f"{len(scen)} run{'s' if len(scen) > 1 else ''} each"
        log(f"tune {folder}: {done} trials done, {max(trials - done, 0)} to run ({runs})")
    run_trials(study, str(start_file.resolve()), specs, scen, objective, trials, workers,
               scheduler, progress, batch)  # fmt: skip
    rows, best = write_outputs(folder, study, loaded, specs, list(scen), objective)
    return TuneResult(folder, list(specs), scen, start, rows, best, objective)


def check_options(
    trials: int, workers: int | None, seed: int, objective: Objective, batch: int = BATCH
) -> None:
    """Refuse options the tuner cannot use: fewer than one trial, worker or trial per batch, an
    aggregate other
    than ``worst`` and ``mean``, a seed the sampler cannot take, and objective weights that are
    not finite and >= 0 (``--saturation-weight nan`` scored every trial as the penalty and wrote
    a ``tuned.yaml`` anyway).

    Raises:
        ConfigError: Naming the option and its valid range.
    """
    if trials < 1:
        raise ConfigError(f"--trials must be at least 1 (got {trials})")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers must be at least 1 (got {workers})")
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ConfigError(f"--batch must be a whole number of at least 1 (got {batch!r})")
    if objective.aggregate not in ("worst", "mean"):
        raise ConfigError(f"aggregate {objective.aggregate!r}: valid are 'worst' and 'mean'")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_END:
        raise ConfigError(f"--seed {seed!r}: give a whole number from 0 to {SEED_END - 1}")
    weights = {"--saturation-weight": objective.saturation_weight,
               "--orientation-weight": objective.orientation_weight}  # fmt: skip
    for option, value in weights.items():
        if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise ConfigError(f"{option} {value!r}: give a finite number >= 0")


def _trial_files(
    config: str | Path,
    overrides: Sequence[str],
    loaded: LoadedConfig,
    scen: dict[str, dict[str, Any]],
    start: dict[str, float],
    items: Sequence[str],
) -> dict[str, str]:
    """``{path: sha256}`` of what the trials read, by content (part of the study's identity):
    the files of the experiment and of each scenario's, and the scenario files (``items``)."""
    files = experiment_files(loaded)
    for scen_name, updates in scen.items():
        try:
            files.update(experiment_files(load_config(config, overrides,
                                                      updates={**updates, **start})))  # fmt: skip
        except ConfigError as exc:
            raise ConfigError(f"scenario {scen_name}: {exc}") from exc
    files.update({item: file_digest(Path(item)) for item in items
                  if Path(item).suffix in (".yaml", ".yml")})  # fmt: skip
    return files


def _write_start(folder: Path, loaded: LoadedConfig) -> Path:
    """``start.yaml``, the experiment every trial runs (rewritten only when it differs)."""
    start_file = folder / START
    text = yaml.safe_dump(loaded.raw, sort_keys=False)
    if not start_file.is_file() or start_file.read_text() != text:
        start_file.write_text(text)
    return start_file
