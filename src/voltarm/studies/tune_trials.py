"""The tuner's trials, asked and told on Dask: up to one trial per worker in flight, each trial
all its scenarios at once (:func:`voltarm.studies.runner.run_jobs`).

A trial is asked of the study only when one has finished and been told, so with one worker the
search is reproducible; with several, which trials are finished when the next is asked depends
on timing (the sampler's constant liar accounts for those in flight).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from voltarm.studies.runner import Job, on_cluster, run_jobs, worker_threads
from voltarm.studies.tune_journal import finished
from voltarm.studies.tune_objective import Objective
from voltarm.studies.tune_space import ParamSpec

if TYPE_CHECKING:
    import optuna

#: What a trial's job is known by: the Optuna trial and its config values.
Asked = tuple["optuna.Trial", dict[str, float]]


def run_trials(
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
    from tqdm import tqdm

    done = finished(study)
    if done >= trials:
        return
    first = dict(next(iter(scenarios.values()), {}))
    with on_cluster(config, first, scheduler, workers, log=tqdm.write) as client:
        parallel = workers or worker_threads(client)
        bar = tqdm(total=trials, initial=done, unit="trial", desc="tune", disable=not progress)
        jobs = _ask(study, specs, scenarios, trials - done)
        for (trial, values), results in run_jobs(client, config, jobs, parallel):
            tell(study, trial, values, results, objective)
            bar.update(1)
        bar.close()


def _ask(
    study: optuna.Study,
    specs: Sequence[ParamSpec],
    scenarios: Mapping[str, Mapping[str, Any]],
    count: int,
) -> Iterator[Job[Asked]]:
    """``count`` trials asked of the study one by one, as they are taken: each with its runs,
    one per scenario (the scenario's updates, then the trial's values)."""
    for _ in range(count):
        trial = study.ask()
        values = {spec.key: spec.suggest(trial) for spec in specs}
        yield (trial, values), {name: {**updates, **values} for name, updates in scenarios.items()}


def tell(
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
