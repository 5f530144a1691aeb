"""Running a study's experiments on Dask, for ``voltarm sweep`` and ``voltarm tune`` alike.

:func:`run_point` is one run anywhere (in the command's process or a Dask worker): it never
raises for the run's own failure, it returns it. :func:`on_cluster` compiles the kernels once in
this process before a local cluster starts (its workers load them from the shared cache), then
connects (:func:`voltarm.studies.cluster.connected`). :func:`run_jobs` keeps a bounded window
of jobs in flight, each job one or more runs, pulling the next job from a lazy iterator only
when one has finished and its caller has taken it: a sweep of a million points never holds a
million futures, and the tuner tells a trial's result before it asks for the next.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator, Mapping
from typing import Any, TypeVar

from voltarm.errors import VoltarmError

#: A job of :func:`run_jobs`: what the caller knows it by, and its runs, name -> updates.
Tag = TypeVar("Tag")
Job = tuple[Tag, Mapping[str, Mapping[str, Any]]]


#: The key of :func:`run_point`'s answer that holds the run's thinned record (not a metric).
RECORD = "record"


def run_point(config: str, updates: Mapping[str, Any], record_every: int = 0) -> dict[str, Any]:
    """Build and run one experiment; return its metrics, or the error it raised.

    Never raises for a run's own failure: a study records it and goes on. Runs without
    numpy's floating-point warnings, as the command line does (:func:`quiet_numerics`): a
    Dask worker would print them, two lines each, for every point that overflows.

    Args:
        config: The experiment file.
        updates: Its dotted-key updates.
        record_every: With ``k > 0``, the answer's :data:`RECORD` is the run's record (also of
            a run that stopped early) at every k-th tick, at most
            :data:`~voltarm.studies.point_records.MAX_ROWS` rows
            (:func:`~voltarm.studies.point_records.thinned`); the metrics are of the full
            record all the same.
    """
    from voltarm.capture import quiet_numerics

    with quiet_numerics():
        return _run_point(config, updates, record_every)


def _run_point(config: str, updates: Mapping[str, Any], record_every: int) -> dict[str, Any]:
    from voltarm.analysis import summary
    from voltarm.config import load_config
    from voltarm.errors import SimulationError
    from voltarm.experiment import Experiment
    from voltarm.studies.point_records import thinned

    started = time.time()
    result = None
    try:
        exp = Experiment.build(load_config(config, updates=dict(updates)))
        try:
            result = exp.run()
            metrics = summary(result)
        except SimulationError as exc:
            result = exc.result
            metrics = summary(exc.result) if exc.result is not None else {}
            metrics.update(status="failed", error=str(exc))
    except VoltarmError as exc:
        metrics = {"status": "failed", "error": str(exc)}
    except Exception as exc:  # a bug must not stop a sweep either; it is recorded
        metrics = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
    metrics["started"] = started
    metrics["pid"] = os.getpid()
    if record_every > 0 and result is not None and len(result) > 0:
        metrics[RECORD] = thinned(result, record_every)
    return metrics


@contextlib.contextmanager
def on_cluster(
    config: str,
    updates: Mapping[str, Any],
    scheduler: str | None,
    workers: int | None,
    log: Callable[[str], None],
) -> Iterator[Any]:
    """A Dask client for the block: of the scheduler at ``scheduler``, or of a local cluster of
    ``workers`` processes after the kernels of ``config`` with ``updates`` are compiled here
    (:func:`voltarm.warmup.compile_before_workers`, which says so through ``log``)."""
    from voltarm.studies.cluster import connected

    if scheduler is None:
        from voltarm.warmup import compile_before_workers

        compile_before_workers(config, dict(updates), log=log)
    with connected(scheduler, workers) as client:  # a bad address is one line
        yield client


def worker_threads(client: Any) -> int:
    """The threads of the cluster's workers (at least 1)."""
    return max(1, sum(client.nthreads().values()))


def run_jobs(
    client: Any, config: str, jobs: Iterator[Job[Tag]], in_flight: int, record_every: int = 0
) -> Iterator[tuple[Tag, dict[str, dict[str, Any]]]]:
    """Run each job's runs, ``run_point(config, updates, record_every)`` as a Dask task each,
    with at most ``in_flight`` jobs submitted at a time; yield ``(tag, {name: metrics})`` as
    each job's runs have all finished, in the order of its runs. A lost worker is recorded as
    the run's failure. The next job is taken from ``jobs`` after the caller has taken a
    finished one."""
    from dask.distributed import as_completed

    queue = as_completed()
    owner: dict[Any, tuple[int, str]] = {}
    pending: dict[int, tuple[Tag, list[str], dict[str, dict[str, Any]]]] = {}
    started = iter(range(1 << 62))

    def submit() -> bool:
        job = next(jobs, None)
        if job is None:
            return False
        tag, runs = job
        number = next(started)
        for name, updates in runs.items():
            future = client.submit(run_point, config, dict(updates), record_every, pure=False)
            owner[future.key] = (number, name)
            queue.add(future)
        pending[number] = (tag, list(runs), {})
        return True

    while len(pending) < in_flight and submit():
        pass
    for future in queue:
        number, name = owner.pop(future.key)
        tag, names, results = pending[number]
        try:
            results[name] = future.result()
        except Exception as exc:  # a worker lost: recorded, the study goes on
            results[name] = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
        if len(results) < len(names):
            continue
        del pending[number]
        yield tag, {n: results[n] for n in names}
        while len(pending) < in_flight and submit():
            pass
