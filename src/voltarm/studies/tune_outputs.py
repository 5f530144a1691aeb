"""What a tuning writes and prints: ``trials.csv`` (one row per trial), ``figures/search.png``,
``tuned.yaml`` (the starting experiment with the best values written in), the short table at the
end (:func:`format_result`) and, when no trial completed, why (:func:`failure_summary`)."""

from __future__ import annotations

import copy
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from voltarm.analysis.metrics import METRICS
from voltarm.config.loader import LoadedConfig, set_key
from voltarm.studies.table import write_csv
from voltarm.studies.tune_objective import Objective
from voltarm.studies.tune_space import ParamSpec, config_values

if TYPE_CHECKING:
    import optuna

TUNED = "tuned.yaml"
TRIALS = "trials.csv"
SEARCH_FIGURE = "figures/search.png"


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
    objective: Objective = field(default_factory=Objective)

    @property
    def counts(self) -> dict[str, int]:
        """Trials per status."""
        out: dict[str, int] = {}
        for row in self.rows:
            out[row["status"]] = out.get(row["status"], 0) + 1
        return out


def trial_rows(
    study: optuna.Study, specs: Sequence[ParamSpec], scenarios: Sequence[str]
) -> list[dict[str, Any]]:
    """One row per trial, as in ``trials.csv``: its number, values, objective, status,
    whether it is the starting config, every metric (per scenario when there are several) and
    its error."""
    from optuna.trial import TrialState

    rows = []
    for t in study.trials:
        row: dict[str, Any] = {"number": t.number, **config_values(specs, t.params)}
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


def _write_trials(path: Path, rows: list[dict[str, Any]], specs: Sequence[ParamSpec],
                  scenarios: Sequence[str]) -> None:  # fmt: skip
    """``trials.csv``: the columns of :func:`trial_rows`, the metrics those rows have."""
    columns = ["number", *(s.key for s in specs), "value", "status", "start"]
    present = {k for row in rows for k in row}
    for name in scenarios:
        prefix = "" if len(scenarios) == 1 else f"{name}."
        if len(scenarios) > 1:
            columns += [f"{name}.value", f"{name}.status"]
        columns += [prefix + m for m in METRICS if prefix + m in present]
    columns.append("error")
    write_csv(path, rows, columns)


def write_outputs(
    folder: Path,
    study: optuna.Study,
    loaded: LoadedConfig,
    specs: Sequence[ParamSpec],
    scenarios: Sequence[str],
    objective: Objective,
) -> tuple[list[dict[str, Any]], dict[str, Any] | None]:
    """Write ``trials.csv``, the search figure and (when a trial completed) ``tuned.yaml``;
    return the rows and the best completed trial's row (lowest value, then lowest number)."""
    from voltarm.analysis.plots import plot_search

    rows = trial_rows(study, specs, scenarios)
    _write_trials(folder / TRIALS, rows, specs, scenarios)
    plot_search(rows, folder / SEARCH_FIGURE, f"Search, {folder.name}")
    completed = [r for r in rows if r["value"] is not None and r["status"] == "completed"]
    best = min(completed, key=lambda r: (r["value"], r["number"])) if completed else None
    if best is not None:
        _write_tuned(folder, loaded.raw, loaded.path.resolve(), best, specs, objective,
                     len(scenarios))  # fmt: skip
    return rows, best


def _write_tuned(
    folder: Path,
    raw: dict[str, Any],
    source: Path,
    best: dict[str, Any],
    specs: Sequence[ParamSpec],
    objective: Objective,
    n_scen: int,
) -> None:
    """``tuned.yaml``: ``raw`` with the best values set, under a comment of where they come
    from; written aside and renamed into place."""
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


def failure_summary(result: TuneResult) -> str:
    """Why no trial completed: the most frequent status and its most frequent error."""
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
