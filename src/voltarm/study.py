"""Studies over many runs: ``voltarm compare`` (controllers or settings side by side on the same
scenarios) and ``voltarm sweep`` (a grid or a seeded random sample over any config keys, run in
parallel on Dask distributed).

A study spec is YAML. Every run is an experiment config plus ``{"dotted.key": value}`` updates;
paths in a spec are relative to the spec file.

Compare::

    name: compare_scara
    scenarios:                       # name -> {config: file, set: {key: value}}
      sim1: {config: scara_sim1.yaml}
      sim2: {config: scara_sim2.yaml}
    common: {uncertainty.payload_mass: 1.0}
    variants:                        # name -> updates applied on top of the scenario
      paper: {}
      task_pd: {controller: {type: task_pd, jacobian_scale: 0.8}}

Sweep::

    name: sweep_scara_jacobian
    config: scara_sim1.yaml
    common: {duration: 12.0}
    grid:                            # every combination ...
      controller.jacobian_scale: [0.4, 0.8, 1.2, 1.6]
      controller.alpha: [0.0, 0.285]
    # ... or: random: {samples: 20, seed: 0, ranges: {controller.alpha: [0.0, 0.5]}}
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError, field_validator, model_validator

from voltarm.analysis.metrics import json_safe
from voltarm.errors import ConfigError, ParameterError, VoltarmError
from voltarm.paths import resolved
from voltarm.safe_yaml import load_json, load_yaml
from voltarm.study_points import MAX_POINTS, GridPoints, RandomPoints, grid_size
from voltarm.study_run import check_base, run_points
from voltarm.validation import StrictModel, check_name, read_text

METRIC_KEYS = (
    "tracking_rms_m",
    "tracking_rms_last_half_m",
    "tracking_max_last_half_m",
    "voltage_max_abs_v",
    "saturation_fraction",
    "energy_j",
    "steps",
    "wall_time_s",
)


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

    config: Path
    set: dict[str, Any] = {}


class CompareSpec(_Spec):
    """Variants (controllers or settings) on scenarios; every pair is one run."""

    name: str
    scenarios: dict[str, Scenario]
    common: dict[str, Any] = {}
    variants: dict[str, dict[str, Any]]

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

    samples: int = Field(gt=0, le=MAX_POINTS)
    seed: int = Field(default=0, ge=0, lt=2**63)
    ranges: dict[str, tuple[float, float]]

    @model_validator(mode="after")
    def _ranges(self) -> RandomSample:
        if not self.ranges:
            raise ValueError("ranges: give at least one key and its [low, high]")
        for key, (low, high) in self.ranges.items():
            if not low <= high:
                raise ValueError(f"ranges.{key}: [{low:g}, {high:g}] is reversed: give [low, high]")
        return self


class SweepSpec(_Spec):
    """A grid or a random sample over config keys of one experiment."""

    name: str
    config: Path
    common: dict[str, Any] = {}
    grid: dict[str, list[Any]] = {}
    random: RandomSample | None = None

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
        return self


def _read_spec(path: Path, model: type[_Spec]) -> Any:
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


# --- one run, anywhere (also in a Dask worker) -----------------------------------------------


def run_point(config: str, updates: Mapping[str, Any]) -> dict[str, Any]:
    """Build and run one experiment; return its metrics, or the error it raised.

    Never raises for a run's own failure: a study records it and goes on. Runs without
    numpy's floating-point warnings, as the command line does (:func:`quiet_numerics`): a
    Dask worker would print them, two lines each, for every point that overflows.
    """
    from voltarm.capture import quiet_numerics

    with quiet_numerics():
        return _run_point(config, updates)


def _run_point(config: str, updates: Mapping[str, Any]) -> dict[str, Any]:
    from voltarm.analysis import summary
    from voltarm.config import load_config
    from voltarm.errors import SimulationError
    from voltarm.experiment import Experiment

    started = time.time()
    try:
        exp = Experiment.build(load_config(config, updates=dict(updates)))
        try:
            result = exp.run()
            metrics = summary(result)
        except SimulationError as exc:
            metrics = summary(exc.result) if exc.result is not None else {}
            metrics.update(status="failed", error=str(exc))
    except VoltarmError as exc:
        metrics = {"status": "failed", "error": str(exc)}
    except Exception as exc:  # a bug must not stop a sweep either; it is recorded
        metrics = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
    metrics["started"] = started
    metrics["pid"] = os.getpid()
    return metrics


# --- compare ---------------------------------------------------------------------------------


@dataclass
class StudyResult:
    """The rows of a study and where they were written."""

    folder: Path
    rows: list[dict[str, Any]] = field(default_factory=list)


STATUSES = ("completed", "diverged", "failed")


def status_counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    """How many rows completed, diverged and failed (a row without a status failed)."""
    counts = dict.fromkeys(STATUSES, 0)
    for row in rows:
        status = row.get("status")
        counts[status if status in counts else "failed"] += 1
    return counts


def format_counts(rows: list[dict[str, Any]]) -> str:
    """``N runs: a completed, b diverged, c failed``."""
    c = status_counts(rows)
    return (
        f"{len(rows)} runs: {c['completed']} completed, {c['diverged']} diverged, "
        f"{c['failed']} failed"
    )


def _reason(row: dict[str, Any]) -> str:
    text = str(row.get("reason") or row.get("error") or "")
    return text.replace("|", "/").replace("\n", " ")


def _table(rows: list[dict[str, Any]], keys: list[str], metrics: tuple[str, ...]) -> str:
    head = "| " + " | ".join([*keys, *metrics, "status", "reason"]) + " |"
    sep = "|" + "|".join(["---"] * (len(keys) + len(metrics) + 2)) + "|"
    lines = [head, sep]
    for row in rows:
        cells = [str(row.get(k, "")) for k in keys]
        for m in metrics:
            v = row.get(m)
            cells.append(f"{v:.4g}" if isinstance(v, float) else ("" if v is None else str(v)))
        status = str(row.get("status", "failed"))
        cells.append(status if status == "completed" else f"**{status}**")
        cells.append(_reason(row))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n\n" + format_counts(rows) + "\n"


def _write_csv(path: Path, rows: list[dict[str, Any]], keys: list[str]) -> None:
    columns = [*keys, *METRIC_KEYS, "status", "reason", "error"]
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({**row, "reason": row.get("reason", "")})
        c = status_counts(rows)
        fh.write(f"# {c['completed']} completed, {c['diverged']} diverged, {c['failed']} failed\n")


def compare(
    spec_path: str | Path, out: str | Path, progress: Callable[[str], None] = print
) -> StudyResult:
    """Run every variant on every scenario, one after the other; write the table (markdown and
    CSV), every run's record, and overlay figures of error and voltage per scenario."""
    from voltarm.analysis import summary
    from voltarm.analysis.plots import plot_overlays
    from voltarm.config import load_config
    from voltarm.errors import RunDirectoryError, RunInterruptedError, SimulationError
    from voltarm.experiment import Experiment
    from voltarm.runs import check_parent, write_folder

    spec_path = Path(spec_path)
    spec: CompareSpec = _read_spec(spec_path, CompareSpec)
    out = check_parent(out)
    base = spec_path.resolve().parent
    # every pair is built (validated) before the first run: an invalid variant stops the
    # comparison before any work, not after the runs before it
    built: dict[tuple[str, str], Experiment] = {}
    for scen_name, scen in spec.scenarios.items():
        for var_name, updates in spec.variants.items():
            # a variant's keys are dotted paths or whole sections (like --set controller={...})
            merged = {**spec.common, **scen.set, **updates}
            try:
                built[scen_name, var_name] = Experiment.build(
                    load_config(base / scen.config, updates=merged)
                )
            except VoltarmError as exc:
                raise ConfigError(f"compare {scen_name} / {var_name}: {exc}") from exc
    rows: list[dict[str, Any]] = []
    results: dict[str, dict[str, Any]] = {scen: {} for scen in spec.scenarios}
    interrupted: BaseException | None = None
    for (scen_name, var_name), exp in built.items():
        progress(f"compare: {scen_name} / {var_name}")
        try:
            result = exp.run()
            metrics = summary(result)
        except SimulationError as exc:
            result = exc.result
            metrics = summary(result) | {"status": "failed", "error": str(exc)}
            if isinstance(exc, RunInterruptedError):
                interrupted = exc
        results[scen_name][var_name] = result
        rows.append({"scenario": scen_name, "variant": var_name, **metrics})
        if interrupted is not None:
            break

    def fill(folder: Path) -> None:
        keys = ["scenario", "variant"]
        (folder / "table.md").write_text(_table(rows, keys, METRIC_KEYS[:6]))
        _write_csv(folder / "table.csv", rows, keys)
        (folder / "spec.yaml").write_text(spec_path.read_text())
        for scen_name, by_variant in results.items():
            for var_name, result in by_variant.items():
                result.save(folder / f"{scen_name}__{var_name}.npz")

    folder = write_folder(out, spec.name, fill)
    try:  # the figures are an optional product: the table and the records are kept
        figures = folder / "figures"
        figures.mkdir(exist_ok=True)
        for scen_name, by_variant in results.items():
            statuses = {r["variant"]: r["status"] for r in rows if r["scenario"] == scen_name}
            if by_variant:
                plot_overlays(by_variant, figures, scen_name, statuses)
    except Exception as exc:
        progress(f"voltarm: warning: compare figures not written: {type(exc).__name__}: {exc}")
    if interrupted is not None:
        raise RunDirectoryError(
            f"compare interrupted: the {len(rows)} runs done are kept in {folder}"
        )
    return StudyResult(folder, rows)


# --- sweep -----------------------------------------------------------------------------------


def sweep_points(spec: SweepSpec) -> Sequence[dict[str, Any]]:
    """The points of a sweep, as a lazy sequence (:mod:`voltarm.study_points`): every grid
    combination, or the seeded random sample."""
    if spec.random is not None and spec.grid:
        raise ConfigError("a sweep has either grid or random, not both")
    if spec.random is not None:
        return RandomPoints(spec.random.samples, spec.random.seed, spec.random.ranges)
    if not spec.grid:
        raise ConfigError("a sweep needs a grid or a random sample")
    return GridPoints(spec.grid)


def point_id(point: Mapping[str, Any], identity: str = "") -> str:
    """A stable name for a point: a hash of its sorted key-values and of ``identity`` (the
    hash of the rest of the experiment: the spec's ``common`` and the base config's content,
    :func:`sweep_identity`), so that a point of a changed experiment is never taken as done."""
    text = json.dumps(point, sort_keys=True, default=str) + identity
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def sweep_identity(spec: SweepSpec, config: Path) -> str:
    """A hash of what every point shares: the base config file's bytes, the spec's ``common``
    updates, and the content of every file they name (URDF, meshes, motor table:
    :func:`voltarm.identity.experiment_files`)."""
    from voltarm.identity import config_files, files_text

    digest = hashlib.sha256(config.read_bytes() if config.is_file() else b"")
    digest.update(json.dumps(spec.common, sort_keys=True, default=str).encode())
    digest.update(files_text(config_files(config, spec.common)).encode())
    return digest.hexdigest()[:16]


def _iter_done(
    points_dir: Path, warn: Callable[[str], None] | None = None
) -> Iterator[tuple[str, dict[str, Any]]]:
    for path in sorted(points_dir.glob("*.json")):
        try:
            record = load_json(path.read_bytes(), str(path), ParameterError)
            if not isinstance(record, dict):
                raise ValueError("not a mapping")
        except (ValueError, OSError) as exc:
            if warn is not None:
                warn(f"voltarm: warning: point file {path} is corrupt ({exc}); it is run again")
                path.replace(path.with_suffix(".corrupt"))
            continue
        yield path.stem, record


IDENTITY = "sweep.json"


def _check_identity(folder: Path, spec: SweepSpec, identity: str, config: Path) -> None:
    """Refuse to resume a sweep folder whose points come from another experiment (its base
    config, its ``common`` part, or a file they name changed: the points would be stale)."""
    from voltarm.identity import changed_files, config_files

    marker = folder / IDENTITY
    files = config_files(config, spec.common)
    if marker.is_file():
        try:
            facts = load_json(marker.read_bytes(), str(marker), ParameterError)
            old, old_files = facts.get("identity"), facts.get("files")
        except (ValueError, OSError, AttributeError):
            old, old_files = None, None
        if old is not None and old != identity:
            changed = changed_files(old_files, files) if old_files is not None else []
            what = (f"the content of {', '.join(changed)} changed since its points were run"
                    if changed else f"the base config {config.name} or the spec's common part "
                    "(or a file they name) changed")  # fmt: skip
            raise ConfigError(
                f"sweep folder {str(folder)!r} holds a sweep of another experiment ({what}): "
                "give another name or --out, or remove the folder to start again"
            )
    elif (folder / "points").is_dir() and any((folder / "points").glob("*.json")):
        raise ConfigError(
            f"sweep folder {str(folder)!r} holds points of an older voltarm whose experiment "
            "cannot be checked: give another name or --out, or remove the folder"
        )
    facts = {"identity": identity, "config": str(config), "common": json_safe(spec.common),
             "files": files}  # fmt: skip
    marker.write_text(json.dumps(facts, indent=2, default=str))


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
    from tqdm import tqdm

    from voltarm.identity import PointFiles
    from voltarm.runs import check_parent

    def _stderr(msg: str) -> None:
        print(msg, file=sys.stderr)

    warn = warn or _stderr
    spec_path = Path(spec_path)
    spec: SweepSpec = _read_spec(spec_path, SweepSpec)
    config_path = resolved(spec_path.resolve().parent / spec.config, f"{spec_path}: config")
    if not config_path.is_file():
        raise ConfigError(f"{spec_path}: config: file not found: {str(config_path)!r}")
    config = str(config_path)
    points = sweep_points(spec)
    check_base(config, spec.name, spec.common, points)
    identity = sweep_identity(spec, config_path)
    point_files = PointFiles(config_path, spec.common)

    def id_of(point: Mapping[str, Any]) -> str:
        return point_id(point, identity + point_files(point))

    from voltarm.study_folder import open_study_folder

    folder = open_study_folder(check_parent(out), spec.name, "sweep", IDENTITY)
    _check_identity(folder, spec, identity, config_path)
    points_dir = folder / "points"
    points_dir.mkdir(exist_ok=True)
    (folder / "spec.yaml").write_text(spec_path.read_text())
    done = {pid for pid, rec in _iter_done(points_dir, warn)
            if not (retry_failed and rec.get("status") == "failed")}  # fmt: skip
    missing = sum(1 for p in points if id_of(p) not in done)
    count = missing if limit is None else min(limit, missing)
    todo = itertools.islice((p for p in points if id_of(p) not in done), count)
    if count:
        first = next(todo)
        if scheduler is None:
            from voltarm.warmup import compile_before_workers

            compile_before_workers(config, {**spec.common, **first}, log=tqdm.write)
        from voltarm.cluster import connected

        with connected(scheduler, workers) as client:
            bar = tqdm(total=len(points), initial=len(points) - count, unit="run",
                       desc=spec.name, disable=not progress)  # fmt: skip
            rest = itertools.chain([first], todo)
            runs = run_points(client, run_point, config, spec.common, rest)
            for point, metrics in runs:
                record = {"point": point, **metrics}
                target = points_dir / f"{id_of(point)}.json"
                tmp = target.with_suffix(".partial")
                tmp.write_text(
                    json.dumps(json_safe(record), indent=2, default=str, allow_nan=False)
                )
                tmp.replace(target)
                bar.update(1)
            bar.close()
    records = {pid: rec for pid, rec in _iter_done(points_dir, warn)}
    rows = [
        {**p, **{k: v for k, v in records[id_of(p)].items() if k != "point"}}
        for p in points
        if id_of(p) in records
    ]
    if len(rows) == len(points):
        keys = list(points[0])
        (folder / "table.md").write_text(_table(rows, keys, METRIC_KEYS[:6]))
        _write_csv(folder / "table.csv", rows, keys)
        from voltarm.analysis.plots import plot_sweep
        from voltarm.study_run import plottable

        try:
            plot = plottable(rows, keys)  # a key of lists or words is no axis
            if plot is not None:
                plot_sweep(plot[0], plot[1], folder / "figures")
        except Exception as exc:  # the figures are optional; the table is kept
            warn(f"voltarm: warning: sweep figures not written: {type(exc).__name__}: {exc}")
    return StudyResult(folder, rows)
