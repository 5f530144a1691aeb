"""The tuner's trials, asked and told on Dask in batches, each trial all its scenarios at once
(:func:`voltarm.studies.runner.run_jobs`).

The study is asked :data:`BATCH` trials (``batch``) at a time; the batch's trials run in
parallel on however many workers there are, and are told in the order they were asked (each as
soon as it and the trials asked before it have finished), before the next batch is asked. So the
sampler's history at every ask (the trials told, and those of its own batch asked before it,
which the sampler's constant liar counts as running) is the same whatever the number of workers
and the order in which runs finish: the same seed and batch give the same trials and the same
best trial on one worker or many. The batch size, not the workers, sets the search: a batch
smaller than the workers leaves some idle.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from voltarm.cli_args import TUNE_BATCH
from voltarm.studies.runner import Job, on_cluster, run_jobs, worker_threads
from voltarm.studies.tune_journal import finished
from voltarm.studies.tune_objective import Objective
from voltarm.studies.tune_space import ParamSpec

if TYPE_CHECKING:
    import optuna

#: What a trial's job is known by: the Optuna trial and its config values.
Asked = tuple["optuna.Trial", dict[str, float]]
#: Trials asked of the study at a time, by default.
BATCH = TUNE_BATCH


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
    batch: int = BATCH,
) -> None:
    """Ask, run on Dask and tell until the study has ``trials`` finished trials, ``batch``
    trials asked at a time and told in the order they were asked (all of a trial's scenarios
    run at once, up to one trial per worker in flight)."""
    from tqdm import tqdm

    from voltarm.progress import progress_bar

    done = finished(study)
    if done >= trials:
        return
    first = dict(next(iter(scenarios.values()), {}))
    with on_cluster(config, first, scheduler, workers, log=tqdm.write) as client:
        parallel = workers or worker_threads(client)
        bar = progress_bar(total=trials, initial=done, unit="trial", desc="tune",
                           disable=not progress)  # fmt: skip
        remaining = trials - done
        while remaining > 0:
            asked = list(_ask(study, specs, scenarios, min(batch, remaining)))
            remaining -= len(asked)
            for (trial, values), results in _in_order(client, config, asked, parallel):
                tell(study, trial, values, results, objective)
                bar.update(1)
        bar.close()


def _in_order(
    client: Any, config: str, asked: Sequence[Job[Asked]], parallel: int
) -> Iterator[tuple[Asked, dict[str, dict[str, Any]]]]:
    """The results of a batch's trials, run with up to ``parallel`` in flight, yielded in the
    order they were asked: each as soon as it and every trial before it have finished."""
    jobs = ((index, runs) for index, (_, runs) in enumerate(asked))
    ready: dict[int, dict[str, dict[str, Any]]] = {}
    following = 0
    for index, results in run_jobs(client, config, jobs, parallel):
        ready[index] = results
        while following in ready:
            yield asked[following][0], ready.pop(following)
            following += 1


def _ask(
    study: optuna.Study,
    specs: Sequence[ParamSpec],
    scenarios: Mapping[str, Mapping[str, Any]],
    count: int,
) -> Iterator[Job[Asked]]:
    """``count`` trials asked of the study one by one, each with its runs, one per scenario (the
    scenario's updates, then the trial's values)."""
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
