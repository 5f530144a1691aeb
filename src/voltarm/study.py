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
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from voltarm.analysis.metrics import json_safe
from voltarm.errors import ConfigError, VoltarmError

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


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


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


class RandomSample(_Spec):
    """A seeded uniform sample of ``samples`` points in the given ranges."""

    samples: int = Field(gt=0)
    seed: int = 0
    ranges: dict[str, tuple[float, float]]


class SweepSpec(_Spec):
    """A grid or a random sample over config keys of one experiment."""

    name: str
    config: Path
    common: dict[str, Any] = {}
    grid: dict[str, list[Any]] = {}
    random: RandomSample | None = None


def _read_spec(path: Path, model: type[_Spec]) -> Any:
    if not path.is_file():
        raise ConfigError(f"study spec not found: {str(path)!r}")
    try:
        raw = yaml.safe_load(path.read_text())
        spec = model.model_validate(raw)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise ConfigError(f"{path}: {where}: {first['msg']}") from exc
    return spec


# --- one run, anywhere (also in a Dask worker) -----------------------------------------------


def run_point(config: str, updates: Mapping[str, Any]) -> dict[str, Any]:
    """Build and run one experiment; return its metrics, or the error it raised.

    Never raises for a run's own failure: a study records it and goes on.
    """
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


def _table(rows: list[dict[str, Any]], keys: list[str], metrics: tuple[str, ...]) -> str:
    head = "| " + " | ".join([*keys, *metrics, "status"]) + " |"
    sep = "|" + "|".join(["---"] * (len(keys) + len(metrics) + 1)) + "|"
    lines = [head, sep]
    for row in rows:
        cells = [str(row.get(k, "")) for k in keys]
        for m in metrics:
            v = row.get(m)
            cells.append(f"{v:.4g}" if isinstance(v, float) else ("" if v is None else str(v)))
        cells.append(str(row.get("status", "")))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _write_csv(path: Path, rows: list[dict[str, Any]], keys: list[str]) -> None:
    columns = [*keys, *METRIC_KEYS, "status", "error"]
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow(row)


def compare(
    spec_path: str | Path, out: str | Path, progress: Callable[[str], None] = print
) -> StudyResult:
    """Run every variant on every scenario, one after the other; write the table (markdown and
    CSV), every run's record, and overlay figures of error and voltage per scenario."""
    from voltarm.analysis import summary
    from voltarm.analysis.plots import plot_overlays
    from voltarm.config import load_config
    from voltarm.errors import SimulationError
    from voltarm.experiment import Experiment
    from voltarm.runs import write_folder

    spec_path = Path(spec_path)
    spec: CompareSpec = _read_spec(spec_path, CompareSpec)
    base = spec_path.resolve().parent
    rows: list[dict[str, Any]] = []
    results: dict[str, dict[str, Any]] = {}
    for scen_name, scen in spec.scenarios.items():
        results[scen_name] = {}
        for var_name, updates in spec.variants.items():
            # a variant's keys are dotted paths or whole sections (like --set controller={...})
            merged = {**spec.common, **scen.set, **updates}
            progress(f"compare: {scen_name} / {var_name}")
            exp = Experiment.build(load_config(base / scen.config, updates=merged))
            try:
                result = exp.run()
                metrics = summary(result)
            except SimulationError as exc:
                result = exc.result
                metrics = summary(result) | {"status": "failed", "error": str(exc)}
            results[scen_name][var_name] = result
            rows.append({"scenario": scen_name, "variant": var_name, **metrics})

    def fill(folder: Path) -> None:
        keys = ["scenario", "variant"]
        (folder / "table.md").write_text(_table(rows, keys, METRIC_KEYS[:6]))
        _write_csv(folder / "table.csv", rows, keys)
        (folder / "spec.yaml").write_text(spec_path.read_text())
        figures = folder / "figures"
        figures.mkdir()
        for scen_name, by_variant in results.items():
            plot_overlays(by_variant, figures, scen_name)
        for scen_name, by_variant in results.items():
            for var_name, result in by_variant.items():
                result.save(folder / f"{scen_name}__{var_name}.npz")

    return StudyResult(write_folder(out, spec.name, fill), rows)


# --- sweep -----------------------------------------------------------------------------------


def sweep_points(spec: SweepSpec) -> list[dict[str, Any]]:
    """The points of a sweep: every grid combination, or the seeded random sample."""
    if spec.random is not None and spec.grid:
        raise ConfigError("a sweep has either grid or random, not both")
    if spec.random is not None:
        rng = np.random.default_rng(spec.random.seed)
        keys = list(spec.random.ranges)
        return [
            {k: float(rng.uniform(*spec.random.ranges[k])) for k in keys}
            for _ in range(spec.random.samples)
        ]
    if not spec.grid:
        raise ConfigError("a sweep needs a grid or a random sample")
    keys = list(spec.grid)
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*spec.grid.values())]


def point_id(point: Mapping[str, Any]) -> str:
    """A stable name for a point: a hash of its sorted key-values."""
    text = json.dumps(point, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def _iter_done(points_dir: Path) -> Iterator[tuple[str, dict[str, Any]]]:
    for path in sorted(points_dir.glob("*.json")):
        yield path.stem, json.loads(path.read_text())


def sweep(
    spec_path: str | Path,
    out: str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    limit: int | None = None,
    progress: bool = True,
) -> StudyResult:
    """Run (or resume) a sweep on Dask distributed.

    The sweep's folder is ``<out>/<name>``; each point's metrics are written to
    ``points/<id>.json`` as soon as it finishes, so a resumed sweep runs only the points not yet
    there. A point whose run raised is recorded with its error. At the end (when every point is
    done) the table and the plots of each metric against the swept keys are (re)written.

    Args:
        spec_path: The sweep spec.
        out: Parent folder of the sweep's folder.
        scheduler: Address of an existing Dask scheduler; default: a local cluster.
        workers: Worker processes of the local cluster (default: the machine's cores).
        limit: Run at most this many missing points now (the rest on a later resume).
        progress: Show a progress bar.
    """
    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    spec_path = Path(spec_path)
    spec: SweepSpec = _read_spec(spec_path, SweepSpec)
    config = str((spec_path.resolve().parent / spec.config).resolve())
    points = sweep_points(spec)
    folder = Path(out) / spec.name
    points_dir = folder / "points"
    points_dir.mkdir(parents=True, exist_ok=True)
    (folder / "spec.yaml").write_text(spec_path.read_text())
    done = {pid for pid, _ in _iter_done(points_dir)}
    todo = [p for p in points if point_id(p) not in done]
    if limit is not None:
        todo = todo[:limit]
    if todo:
        cluster = None
        if scheduler is None:
            from voltarm.warmup import compile_before_workers

            compile_before_workers(config, {**spec.common, **todo[0]}, log=tqdm.write)
            n = workers or os.cpu_count() or 1
            cluster = LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0"
            )
        client = Client(scheduler or cluster)
        try:
            futures = {
                client.submit(run_point, config, {**spec.common, **p}, pure=False): p for p in todo
            }
            bar = tqdm(total=len(points), initial=len(done), unit="run", desc=spec.name,
                       disable=not progress)  # fmt: skip
            for future in as_completed(futures):
                point = futures[future]
                metrics = future.result()
                record = {"point": point, **metrics}
                target = points_dir / f"{point_id(point)}.json"
                tmp = target.with_suffix(".partial")
                tmp.write_text(
                    json.dumps(json_safe(record), indent=2, default=str, allow_nan=False)
                )
                tmp.replace(target)
                bar.update(1)
            bar.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    records = {pid: rec for pid, rec in _iter_done(points_dir)}
    rows = [
        {**p, **{k: v for k, v in records[point_id(p)].items() if k != "point"}}
        for p in points
        if point_id(p) in records
    ]
    if len(rows) == len(points):
        keys = list(points[0])
        (folder / "table.md").write_text(_table(rows, keys, METRIC_KEYS[:6]))
        _write_csv(folder / "table.csv", rows, keys)
        from voltarm.analysis.plots import plot_sweep

        plot_sweep(rows, keys, folder / "figures")
    return StudyResult(folder, rows)
