"""The records ``voltarm plot`` draws, found from what the command line names.

A source is one of:

- a run folder of ``voltarm run`` (its ``results.npz``), labelled by the folder's name;
- a sweep or Monte Carlo folder (``sweep.json``): every point that kept a record
  (``points/<id>.npz``), labelled by its values;
- a compare folder (``table.md`` and ``<scenario>__<variant>.npz`` files): every run;
- one record file: a point's ``points/<id>.npz`` (or its ``.json``, or the path without a
  suffix) or a comparison's ``<scenario>__<variant>.npz``.

``--where KEY=VALUE`` keeps, of a folder's records, those whose point has that value (a YAML
value, or its text: ``variant=task_pd``, ``sample=3``, ``scenario=sim1``); named files are
always kept. At most :data:`MAX_RECORDS` records go into one figure.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from voltarm.errors import ConfigError, RunDirectoryError
from voltarm.run_folder import RESULTS, SUMMARY
from voltarm.safe_yaml import load_json, load_yaml
from voltarm.sim import SimResult
from voltarm.studies.sweep_folder import IDENTITY, POINTS

#: The most records one figure overlays.
MAX_RECORDS = 50
#: The columns of a point that name it before its drawn or swept values.
_NAMING = ("scenario", "variant", "sample")


def point_label(point: Mapping[str, Any]) -> str:
    """``task_pd, sample 3`` (a Monte Carlo point), ``sim1 / paper`` (a comparison's run) or
    ``controller.alpha=0.1, controller.kd=80`` (a grid point)."""
    named = [k for k in _NAMING if k in point]
    if named:
        parts = [f"sample {point[k]}" if k == "sample" else str(point[k]) for k in named]
        return (" / " if "scenario" in point else ", ").join(parts)

    def text(v: Any) -> str:
        return f"{v:.4g}" if isinstance(v, float) and math.isfinite(v) else str(v)

    return ", ".join(f"{k}={text(v)}" for k, v in point.items()) or "point"


def _point_of(record: Path) -> dict[str, Any] | None:
    """The ``point`` of a record's ``.json`` sibling, or None."""
    meta = record.with_suffix(".json")
    if not meta.is_file():
        return None
    try:
        loaded = load_json(meta.read_bytes(), str(meta), RunDirectoryError)
    except (RunDirectoryError, OSError):
        return None
    point = loaded.get("point") if isinstance(loaded, dict) else None
    return point if isinstance(point, dict) else None


def _compare_point(record: Path) -> dict[str, Any] | None:
    scenario, sep, variant = record.stem.partition("__")
    return {"scenario": scenario, "variant": variant} if sep else None


def _matches(point: Mapping[str, Any] | None, where: Mapping[str, Any]) -> bool:
    if not where:
        return True
    if point is None:
        return False
    return all(k in point and (point[k] == v or str(point[k]) == str(v)) for k, v in where.items())


def parse_where(items: Sequence[str]) -> dict[str, Any]:
    """``["variant=task_pd", "sample=3"]`` as ``{"variant": "task_pd", "sample": 3}``.

    Raises:
        ConfigError: An item without ``=``.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--where {item!r}: expected KEY=VALUE, e.g. variant=task_pd")
        out[key.strip()] = load_yaml(text, f"--where {key}: value {text[:40]!r}")
    return out


def _file(path: Path) -> tuple[Path, dict[str, Any] | None]:
    """A named record file and its point."""
    record = path if path.suffix == ".npz" else path.with_suffix(".npz")
    if not record.is_file():
        if path.suffix == ".json" or path.with_suffix(".json").is_file():
            raise RunDirectoryError(
                f"point {str(path)!r} kept no record ({record.name} is missing: a study of "
                "record_every: 0, or of a voltarm that kept none)"
            )
        raise RunDirectoryError(
            f"{str(path)!r} is not a run folder, a study folder or a record file (.npz)"
        )
    return record, _point_of(record) or _compare_point(record)


def _folder(path: Path, where: Mapping[str, Any]) -> list[tuple[Path, dict[str, Any] | None]]:
    """The records of a sweep or compare folder that match ``where``."""
    if (path / IDENTITY).is_file():
        files = sorted(p for p in (path / POINTS).glob("*.npz") if ".partial" not in p.name)
        found = [(p, _point_of(p)) for p in files]
    else:
        files = sorted(p for p in path.glob("*__*.npz") if ".partial" not in p.name)
        found = [(p, _compare_point(p)) for p in files]
    if not files:
        raise RunDirectoryError(
            f"{str(path)!r} holds no records: not a run, sweep or compare folder, or a study "
            "run with record_every: 0"
        )
    kept = [(p, point) for p, point in found if _matches(point, where)]
    if not kept:
        wanted = ", ".join(f"{k}={v}" for k, v in where.items())
        raise RunDirectoryError(f"no record of {str(path)!r} has {wanted}")
    return kept


def find_records(
    paths: Sequence[str | Path], where: Mapping[str, Any]
) -> list[tuple[str, SimResult]]:
    """``(label, record)`` of every source (see the module's docstring), loaded and checked.

    Raises:
        RunDirectoryError: A path that is none of the sources, a point without a record, a
            folder with no record that matches, an unreadable record, or more than
            :data:`MAX_RECORDS` records.
    """
    from voltarm.runs import load_run

    out: list[tuple[str, SimResult]] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir() and ((path / RESULTS).is_file() or (path / SUMMARY).is_file()):
            out.append((path.name, load_run(path)[0]))
            continue
        found = _folder(path, where) if path.is_dir() else [_file(path)]
        if len(out) + len(found) > MAX_RECORDS:
            raise RunDirectoryError(
                f"{len(out) + len(found)} records or more to draw, at most {MAX_RECORDS} in one "
                "figure: choose with --where KEY=VALUE (e.g. variant=task_pd, sample=3)"
            )
        for record, point in found:
            label = point_label(point) if point else record.stem
            out.append((label, SimResult.load(record)))
    return out


def check_signals(records: Sequence[tuple[str, SimResult]], signals: Sequence[str]) -> None:
    """Refuse a signal a record lacks, naming what it has.

    Raises:
        ConfigError: ``--signal x: record 'y' has no signal 'x'; recorded: ...``.
    """
    if not signals:
        raise ConfigError("give at least one --signal NAME (e.g. --signal e --signal v)")
    for name in signals:
        for label, result in records:
            if name == "t" or name not in result:
                have = ", ".join(sorted(result))
                raise ConfigError(
                    f"--signal {name}: record {label!r} has no signal {name!r}; recorded: {have}"
                )
