"""What a Monte Carlo study concludes: the probability of success with its interval, the
percentiles of each metric, the worst samples; written as ``study.json`` and drawn as figures.

A Monte Carlo study is a sweep with ``samples:`` (:mod:`voltarm.studies.spec`): each variant
(and grid point) runs on the same drawn samples, and each such group is summarised on its own.
A sample succeeds when its run's status is ``completed`` and the spec's ``success`` metric is
below (or above) its bound; a sample that diverged or failed (also one whose drawn values the
experiment refuses) counts as no success. The probability is ``k / n`` with the Wilson score
interval at 95 % (:func:`wilson_interval`), which keeps inside ``[0, 1]`` and stays honest at
``k = 0`` and ``k = n``, where the normal approximation collapses to a point.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from statistics import NormalDist
from typing import Any

import numpy as np

from voltarm.analysis.metrics import json_safe
from voltarm.studies.samples import SAMPLE
from voltarm.studies.spec import RESERVED, VARIANT, Success, SweepSpec
from voltarm.studies.table import TABLE_METRICS, status_counts

#: The file of a Monte Carlo study's conclusions, beside its table.
STUDY_JSON = "study.json"
#: The figures, beside the table.
CDF_PNG = "success_cdf.png"
SCATTER_PNG = "success_scatter.png"
#: The confidence of the interval, and the percentiles reported of every metric.
CONFIDENCE = 0.95
PERCENTILES = (5, 50, 95)
#: The worst samples reported per group.
WORST = 5


def wilson_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion ``k / n``.

    With ``z`` the normal quantile of ``(1 + confidence) / 2``, the bounds are
    ``(k + z^2/2 -+ z sqrt(k (n - k) / n + z^2 / 4)) / (n + z^2)``
    (Wilson 1927; the ``proportion_ci(method="wilson")`` of :func:`scipy.stats.binomtest`).

    Raises:
        ValueError: If not ``0 <= k <= n`` and ``n >= 1``.
    """
    if not (n >= 1 and 0 <= k <= n):
        raise ValueError(f"a proportion needs 0 <= k <= n and n >= 1 (got {k} of {n})")
    z = NormalDist().inv_cdf((1.0 + confidence) / 2.0)
    z2 = z * z
    centre = (k + z2 / 2.0) / (n + z2)
    half = z / (n + z2) * math.sqrt(k * (n - k) / n + z2 / 4.0)
    return max(0.0, centre - half), min(1.0, centre + half)


def group_keys(spec: SweepSpec) -> list[str]:
    """The columns that tell a study's groups apart: the variant, then the grid's keys."""
    return ([VARIANT] if spec.variants else []) + list(spec.grid)


def group_label(group: Mapping[str, Any]) -> str:
    """``paper_fuzzy``, ``paper_fuzzy, controller.alpha=0.1``, or ``all``."""
    parts = [str(v) if k == VARIANT else f"{k}={v}" for k, v in group.items()]
    return ", ".join(parts) or "all"


def groups_of(
    rows: Sequence[Mapping[str, Any]], keys: Sequence[str]
) -> dict[str, list[Mapping[str, Any]]]:
    """The rows by :func:`group_label` of their ``keys``' values, in the order first met."""
    out: dict[str, list[Mapping[str, Any]]] = {}
    for row in rows:
        out.setdefault(group_label({k: row.get(k) for k in keys}), []).append(row)
    return out


def _finite(value: Any) -> bool:
    return (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value))  # fmt: skip


def percentiles(rows: Sequence[Mapping[str, Any]], metric: str) -> dict[str, float] | None:
    """The 5th, 50th and 95th percentiles (numpy's linear rule) of ``metric`` over the
    completed rows with a finite value; None when there is none."""
    values = [float(r[metric]) for r in rows
              if r.get("status") == "completed" and _finite(r.get(metric))]  # fmt: skip
    if not values:
        return None
    found = np.percentile(np.array(values), PERCENTILES)
    return {f"p{p}": float(v) for p, v in zip(PERCENTILES, found, strict=True)}


def _badness(row: Mapping[str, Any], success: Success | None, metric: str) -> tuple[int, float]:
    """A sort key, worst first: a run that did not complete, then the metric the furthest on the
    failing side of the bound."""
    value: Any = row.get(metric)
    done = row.get("status") == "completed" and _finite(value)
    if not done:
        return (0, 0.0)
    sign = -1.0 if success is not None and success.above is not None else 1.0
    return (1, -sign * float(value))


def worst_samples(
    rows: Sequence[Mapping[str, Any]], drawn: Sequence[str], success: Success | None, metric: str
) -> list[dict[str, Any]]:
    """The :data:`WORST` worst rows: their sample index, point id (its record is
    ``points/<id>.npz``, for ``voltarm plot``), drawn values, status, metric and reason."""
    ranked = sorted(rows, key=lambda r: _badness(r, success, metric))[:WORST]
    return [
        {
            SAMPLE: r.get(SAMPLE),
            "id": r.get("id"),
            "values": {k: r.get(k) for k in drawn},
            "status": r.get("status", "failed"),
            metric: r.get(metric),
            "success": success.holds(dict(r)) if success is not None else None,
            "reason": r.get("reason") or r.get("error"),
        }
        for r in ranked
    ]


def _metric(spec: SweepSpec) -> str:
    return spec.success.metric if spec.success is not None else "tracking_max_last_half_m"


def summarise(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The content of ``study.json`` for a finished Monte Carlo study."""
    assert spec.samples is not None
    metric, success = _metric(spec), spec.success
    drawn = list(spec.samples.keys)
    metrics = list(dict.fromkeys([*([metric] if success else []), *TABLE_METRICS]))
    groups: dict[str, dict[str, Any]] = {}
    keys = group_keys(spec)
    for label, members in groups_of(rows, keys).items():
        entry: dict[str, Any] = {
            "group": {k: members[0].get(k) for k in keys},
            "n": len(members),
            "counts": status_counts([dict(m) for m in members]),
        }
        if success is not None:
            k = sum(1 for m in members if success.holds(dict(m)))
            entry.update(successes=k, success_probability=k / len(members),
                         success_ci95=list(wilson_interval(k, len(members))))  # fmt: skip
        entry["percentiles_completed"] = {m: percentiles(members, m) for m in metrics}
        entry["worst"] = worst_samples(members, drawn, success, metric)
        groups[label] = entry
    out: dict[str, Any] = {
        "kind": "montecarlo",
        "name": spec.name,
        "samples": {"n": spec.samples.n, "seed": spec.samples.seed,
                    "method": spec.samples.method,
                    "keys": {k: {d.kind: list(d.args)} for k, d in spec.samples.keys.items()}},
        "success": None if success is None else {
            "metric": success.metric, "below": success.below, "above": success.above,
            "rule": success.text()},
        "interval": f"Wilson score, {CONFIDENCE:.0%}",
        "percentiles": list(PERCENTILES),
    }  # fmt: skip
    if success is not None:
        out["success_probability"] = {g: e["success_probability"] for g, e in groups.items()}
        out["success_ci95"] = {g: e["success_ci95"] for g, e in groups.items()}
    out["groups"] = groups
    return out


def summary_lines(study: Mapping[str, Any]) -> list[str]:
    """One line per group: ``paper_fuzzy: P(success) = 0.98 [0.95, 0.99] (251 of 256)``."""
    lines = []
    for label, entry in study.get("groups", {}).items():
        if "success_probability" not in entry:
            lines.append(f"{label}: {entry['n']} samples, {entry['counts']}")
            continue
        lo, hi = entry["success_ci95"]
        lines.append(
            f"{label}: P(success) = {entry['success_probability']:.3f}, 95 % interval "
            f"[{lo:.3f}, {hi:.3f}] ({entry['successes']} of {entry['n']})"
        )
    if study.get("success"):
        lines.append(f"success: {study['success']['rule']}")
    return lines


def write_study(
    folder: Path, spec: SweepSpec, rows: Sequence[Mapping[str, Any]], warn: Callable[[str], None]
) -> dict[str, Any]:
    """``study.json`` (:func:`summarise`), and the figures beside the table (optional: a
    failure is a warning)."""
    from voltarm.analysis.montecarlo_plots import plot_metric_cdf, plot_metric_vs_keys

    assert spec.samples is not None
    study = summarise(spec, rows)
    text = json.dumps(json_safe(study), indent=2, default=str, allow_nan=False)
    tmp = folder / (STUDY_JSON + ".partial")
    tmp.write_text(text)
    tmp.replace(folder / STUDY_JSON)
    metric, success = _metric(spec), spec.success
    bound = None if success is None else (success.below if success.below is not None
                                          else success.above)  # fmt: skip
    groups = groups_of(rows, group_keys(spec))
    ok = {g: [success.holds(dict(r)) if success else r.get("status") == "completed"
              for r in members] for g, members in groups.items()}  # fmt: skip
    labels = {g: _legend(g, study["groups"][g]) for g in groups}
    try:
        plot_metric_cdf(groups, metric, bound, labels, folder / CDF_PNG)
        drawn = [k for k in spec.samples.keys if k not in RESERVED]
        plot_metric_vs_keys(groups, ok, drawn, metric, bound, folder / SCATTER_PNG)
    except Exception as exc:  # the figures are optional; study.json is kept
        warn(f"voltarm: warning: Monte Carlo figures not written: {type(exc).__name__}: {exc}")
    return study


def _legend(label: str, entry: Mapping[str, Any]) -> str:
    if "success_probability" not in entry:
        return label
    lo, hi = entry["success_ci95"]
    return f"{label}: P = {entry['success_probability']:.3f} [{lo:.3f}, {hi:.3f}]"
