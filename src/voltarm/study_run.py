"""Running a sweep's points: its base config checked first, then a bounded window in flight.

:func:`check_base` refuses, before any folder or cluster, a sweep whose every point would fail
the same way (the base config with the spec's ``common`` part does not build), as ``compare``
refuses an invalid variant; it exited 0 with every point failed. :func:`run_points` submits the
points to Dask a few per worker at a time, from a lazy iterator, so that a sweep of a million
points never holds a million futures.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from voltarm.errors import ConfigError, VoltarmError

#: Points in flight per worker thread: enough that no worker waits for the next one.
WINDOW_PER_WORKER = 4


def check_base(
    config: str, name: str, common: Mapping[str, Any], points: Sequence[Mapping[str, Any]]
) -> None:
    """Refuse a sweep whose base config, with ``common``, does not build, and does not with the
    first point's values either (which may be what the base lacks).

    Raises:
        ConfigError: With the base config's error.
    """
    from voltarm.config import load_config
    from voltarm.experiment import Experiment

    try:
        Experiment.build(load_config(config, updates=dict(common)))
        return
    except VoltarmError as exc:
        error = exc
    try:
        Experiment.build(load_config(config, updates={**common, **points[0]}))
    except VoltarmError:
        raise ConfigError(f"sweep {name}: every point would fail: {error}") from error


def run_points(
    client: Any,
    run: Callable[[str, Mapping[str, Any]], dict[str, Any]],
    config: str,
    common: Mapping[str, Any],
    todo: Iterator[dict[str, Any]],
) -> Iterator[tuple[dict[str, Any], dict[str, Any]]]:
    """Run ``run(config, {**common, **point})`` on Dask for each point of ``todo``, at most
    :data:`WINDOW_PER_WORKER` per worker thread in flight; yield ``(point, metrics)`` as each
    finishes. A lost worker is recorded as the point's failure."""
    from dask.distributed import as_completed

    window = WINDOW_PER_WORKER * max(1, sum(client.nthreads().values()))
    queue = as_completed()
    owner: dict[Any, dict[str, Any]] = {}

    def submit() -> None:
        point = next(todo, None)
        if point is not None:
            future = client.submit(run, config, {**common, **point}, pure=False)
            owner[future.key] = point
            queue.add(future)

    for _ in range(window):
        submit()
    for future in queue:
        point = owner.pop(future.key)
        try:
            metrics = future.result()
        except Exception as exc:  # a worker lost: recorded, the sweep goes on
            metrics = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
        submit()
        yield point, metrics


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def plottable(
    rows: Sequence[Mapping[str, Any]], keys: Sequence[str]
) -> tuple[list[dict[str, Any]], list[str]] | None:
    """The rows and keys a sweep's figures can draw: the first key whose every value is a
    number is the x axis, the others group the points (a list or mapping value by its text).
    None when no key is numeric (a sweep over disturbance lists or controller types): the
    table says it all. A sweep of ``disturbance: [[], [...]]`` made the figures fail with
    ``TypeError: float() argument must be ... not 'list'``."""
    numeric = [k for k in keys if all(_number(row.get(k)) for row in rows)]
    if not numeric:
        return None
    order = [numeric[0], *(k for k in keys if k != numeric[0])]

    def label(value: Any) -> Any:
        return value if _number(value) or isinstance(value, str) or value is None else repr(value)

    out = [{**row, **{k: label(row.get(k)) for k in order[1:]}} for row in rows]
    return out, order
