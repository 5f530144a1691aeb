"""``voltarm sweep``: a grid, a seeded random sample or a Monte Carlo study over any config
keys of one experiment, run in parallel on Dask distributed and resumed where it stopped.

The sweep's folder is ``<out>/<name>`` (:mod:`voltarm.studies.sweep_folder`): each point's
record is written as soon as it finishes, so a resumed sweep runs only the points not yet
there. When every point is done, the table and the figures of each metric against the swept
keys are (re)written; a Monte Carlo study (``samples:``) writes ``study.json`` and its
figures instead of those (:mod:`voltarm.studies.montecarlo`).

A Monte Carlo study is a sweep, not a command of its own: its samples are points like a grid's,
so it runs on the same local or Dask cluster, is resumed the same way (a point's id hashes its
drawn values, and the draw is prefix-stable: a larger ``n`` keeps the points run), and keeps the
same folder, tables and failure handling.
"""

from __future__ import annotations

import itertools
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from voltarm.errors import ConfigError, VoltarmError
from voltarm.paths import resolved
from voltarm.studies.point_records import write_record
from voltarm.studies.points import GridPoints, ProductPoints, RandomPoints
from voltarm.studies.runner import RECORD, on_cluster, run_jobs, worker_threads
from voltarm.studies.samples import SamplePoints
from voltarm.studies.spec import RESERVED, VARIANT, SweepSpec, read_spec
from voltarm.studies.sweep_folder import (
    IDENTITY,
    POINTS,
    PointIds,
    check_identity,
    read_points,
    write_point,
)
from voltarm.studies.table import StudyResult, write_tables

#: Points in flight per worker thread: enough that no worker waits for the next one.
WINDOW_PER_WORKER = 4


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr)


def sweep(
    spec_path: str | Path,
    out: str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    limit: int | None = None,
    progress: bool = True,
    retry_failed: bool = False,
    warn: Callable[[str], None] | None = None,
) -> StudyResult:
    """Run (or resume) a sweep on Dask distributed.

    The sweep's folder is ``<out>/<name>``; each point's metrics are written to
    ``points/<id>.json`` as soon as it finishes, so a resumed sweep runs only the points not yet
    there. A point's id hashes its values, the spec's ``common`` part and the base config's
    content; a resume whose base config or ``common`` changed is refused (``sweep.json`` keeps
    what the folder's points were run with; the grid or the random sample may change). A point
    whose run raised is recorded as ``failed`` with its error and is not run again unless
    ``retry_failed`` (a ``diverged`` point is a result, not an accident, and is kept). A point
    file that does not parse is named in a warning, set aside as ``.corrupt`` and run again. At
    the end (when every point is done) the table and the plots of each metric against the swept
    keys are (re)written; the table ends with how many points completed, diverged and failed.

    Args:
        spec_path: The sweep spec.
        out: Parent folder of the sweep's folder.
        scheduler: Address of an existing Dask scheduler (5 s to connect); default: a local
            cluster.
        workers: Worker processes of the local cluster (default: the machine's cores).
        limit: Run at most this many missing points now (the rest on a later resume).
        progress: Show a progress bar.
        retry_failed: Run the points recorded as ``failed`` again.
        warn: Where warnings go (default: stderr).
    """
    warn = warn or _stderr
    spec_path = Path(spec_path)
    spec = read_spec(spec_path, SweepSpec)
    config = resolved(spec_path.resolve().parent / spec.config, f"{spec_path}: config")
    if not config.is_file():
        raise ConfigError(f"{spec_path}: config: file not found: {str(config)!r}")
    points = sweep_points(spec)
    check_base(str(config), spec.name, spec.common, point_updates(spec, points[0]))
    _check_samples(str(config), spec, spec_path, warn)
    ids = PointIds(spec, config, (lambda p: own_updates(spec, p)) if spec.samples else None)
    folder = _open_folder(out, spec, spec_path, ids.identity, config)
    points_dir = folder / POINTS
    done = {pid for pid, rec in read_points(points_dir, warn)
            if not (retry_failed and rec.get("status") == "failed")}  # fmt: skip
    missing = sum(1 for p in points if ids(p) not in done)
    count = missing if limit is None else min(limit, missing)
    todo = itertools.islice((p for p in points if ids(p) not in done), count)
    if count:
        bar = dict(total=len(points), initial=len(points) - count, desc=spec.name,
                   disable=not progress)  # fmt: skip
        _run_missing(str(config), spec, todo, ids, points_dir, scheduler, workers, bar)
    records = dict(read_points(points_dir, warn))
    rows = [
        {**p, **{k: v for k, v in records[pid].items() if k != "point"}, "id": pid}
        for p, pid in ((p, ids(p)) for p in points)
        if pid in records
    ]
    if len(rows) == len(points):
        _write_results(folder, spec, rows, list(points[0]), warn)
    return StudyResult(folder, rows)


def sweep_points(spec: SweepSpec) -> Sequence[dict[str, Any]]:
    """The points of a sweep, as a lazy sequence (:mod:`voltarm.studies.points`): every grid
    combination, the seeded random sample, or a Monte Carlo study's samples times its variants
    times its grid (``{"variant": name, grid key: value, ..., "sample": i, drawn key: value}``,
    the samples varying slowest)."""
    if spec.random is not None and spec.grid:
        raise ConfigError("a sweep has either grid or random, not both")
    if spec.samples is not None:
        s = spec.samples
        parts: list[Sequence[dict[str, Any]]] = [
            SamplePoints(s.n, s.seed, s.method, s.distributions())
        ]
        if spec.variants:
            parts.append([{VARIANT: name} for name in spec.variants])
        if spec.grid:
            parts.append(GridPoints(spec.grid))
        return ProductPoints(parts, columns=[*range(1, len(parts)), 0])
    if spec.random is not None:
        return RandomPoints(spec.random.samples, spec.random.seed, spec.random.ranges)
    if not spec.grid:
        raise ConfigError("a sweep needs a grid or a random sample")
    return GridPoints(spec.grid)


def own_updates(spec: SweepSpec, point: Mapping[str, Any]) -> dict[str, Any]:
    """A point's updates beyond ``common``: its values, after (in a Monte Carlo study) its
    variant's updates and without the ``variant`` and ``sample`` columns."""
    if spec.samples is None:
        return dict(point)
    own = {k: v for k, v in point.items() if k not in RESERVED}
    return {**spec.variants.get(point.get(VARIANT, ""), {}), **own}


def point_updates(spec: SweepSpec, point: Mapping[str, Any]) -> dict[str, Any]:
    """The config updates of a point: the spec's ``common``, then :func:`own_updates`."""
    return {**spec.common, **own_updates(spec, point)}


def _check_samples(
    config: str, spec: SweepSpec, spec_path: Path, warn: Callable[[str], None]
) -> None:
    """A Monte Carlo study's drawn keys checked (:mod:`voltarm.studies.sample_keys`); a
    warning for a Sobol' sample of an ``n`` that is not a power of two."""
    from voltarm.studies.sample_keys import check_sampled_keys

    if spec.samples is None:
        return
    check_sampled_keys(config, spec, spec_path)
    n = spec.samples.n
    if spec.samples.method == "sobol" and n & (n - 1):
        low, high = 1 << (n.bit_length() - 1), 1 << n.bit_length()
        warn(f"voltarm: warning: {spec_path}: samples.n: a Sobol' sample is balanced at a power "
             f"of two; {n} is not (e.g. {low} or {high})")  # fmt: skip


def check_base(config: str, name: str, common: Mapping[str, Any], first: Mapping[str, Any]) -> None:
    """Refuse, before any folder or cluster, a sweep whose every point would fail the same way:
    its base config, with ``common``, does not build, and does not with the first point's
    updates ``first`` either (which may be what the base lacks); as ``compare`` refuses an
    invalid variant (such a sweep exited 0 with every point failed).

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
        Experiment.build(load_config(config, updates=dict(first)))
    except VoltarmError:
        raise ConfigError(f"sweep {name}: every point would fail: {error}") from error


def _open_folder(
    out: str | Path, spec: SweepSpec, spec_path: Path, identity: str, config: Path
) -> Path:
    """The sweep's folder, new or of the same experiment, with its ``points/`` and a copy of
    the spec."""
    from voltarm.runs import check_parent
    from voltarm.studies.folder import open_study_folder

    folder = open_study_folder(check_parent(out), spec.name, "sweep", IDENTITY)
    check_identity(folder, spec, identity, config)
    (folder / POINTS).mkdir(exist_ok=True)
    (folder / "spec.yaml").write_text(spec_path.read_text())
    return folder


def _run_missing(
    config: str,
    spec: SweepSpec,
    todo: Iterator[dict[str, Any]],
    ids: PointIds,
    points_dir: Path,
    scheduler: str | None,
    workers: int | None,
    bar_options: dict[str, Any],
) -> None:
    """Run the points of ``todo`` on Dask, writing each point's record as it finishes."""
    from tqdm import tqdm

    from voltarm.progress import progress_bar

    first = next(todo)
    updates = point_updates(spec, first)
    with on_cluster(config, updates, scheduler, workers, log=tqdm.write) as client:
        bar = progress_bar(unit="run", **bar_options)
        jobs = ((p, {"": point_updates(spec, p)}) for p in itertools.chain([first], todo))
        window = WINDOW_PER_WORKER * worker_threads(client)
        for point, runs in run_jobs(client, config, jobs, window, spec.record_every):
            pid, metrics = ids(point), runs[""]
            record = metrics.pop(RECORD, None)
            if record is not None:  # before the point's metrics, which mark it done
                write_record(points_dir, pid, record)
            write_point(points_dir, pid, {"point": point, **metrics})
            bar.update(1)
        bar.close()


def _write_results(
    folder: Path,
    spec: SweepSpec,
    rows: list[dict[str, Any]],
    keys: list[str],
    warn: Callable[[str], None],
) -> None:
    """The tables, and the figures of each metric against the swept keys (optional: a failure
    is a warning, the tables are kept); a Monte Carlo study's ``study.json`` and figures
    instead of the latter."""
    from voltarm.analysis.plots import plot_sweep

    write_tables(folder, rows, keys)
    if spec.samples is not None:
        from voltarm.studies.montecarlo import write_study

        write_study(folder, spec, rows, warn)
        return
    try:
        plot = plottable(rows, keys)  # a key of lists or words is no axis
        if plot is not None:
            plot_sweep(plot[0], plot[1], folder / "figures")
    except Exception as exc:  # the figures are optional; the table is kept
        warn(f"voltarm: warning: sweep figures not written: {type(exc).__name__}: {exc}")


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
