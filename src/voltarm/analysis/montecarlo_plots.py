"""The figures of a Monte Carlo study (PNG, matplotlib), drawn from its rows only.

- :func:`plot_metric_cdf`: the empirical distribution function of the success metric, one
  curve per group, the bound marked; a sample that did not complete counts as beyond every
  value, so a curve ends at the share of samples that completed;
- :func:`plot_metric_vs_keys`: the metric against each drawn key, a panel per key, a colour
  per group: a success filled, a failure hollow, a run that did not complete as a cross at the
  panel's top.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

_DPI = 120


def _value(row: Mapping[str, Any], metric: str) -> float:
    """The metric of a completed row, else infinity (beyond every value)."""
    v: Any = row.get(metric)
    ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
    return float(v) if ok and row.get("status") == "completed" else math.inf


def plot_metric_cdf(
    groups: Mapping[str, Sequence[Mapping[str, Any]]],
    metric: str,
    bound: float | None,
    labels: Mapping[str, str],
    path: Path,
) -> Path:
    """The empirical CDF of ``metric`` per group, with the success bound as a dashed line."""
    fig = Figure(figsize=(7, 4.2), layout="constrained")
    ax = fig.subplots()
    positive = True
    for i, (group, rows) in enumerate(groups.items()):
        values = np.sort([_value(r, metric) for r in rows])
        finite = values[np.isfinite(values)]
        positive = positive and bool(np.all(finite > 0))
        if finite.size:  # from 0 at the smallest value, up 1/n at each
            xs = np.concatenate([finite[:1], finite])
            share = np.arange(0, finite.size + 1) / values.size
            ax.step(xs, share, where="post", color=f"C{i}", label=labels.get(group, group))
    if bound is not None:
        ax.axvline(bound, color="0.3", ls="--", lw=1.0, label=f"bound {bound:g}")
    ax.set_xlabel(metric)
    ax.set_ylabel("share of samples at or below")
    ax.set_ylim(0.0, 1.02)
    if positive and metric.startswith("tracking"):
        ax.set_xscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("Monte Carlo: empirical distribution (runs that did not complete: beyond)")
    fig.savefig(path, dpi=_DPI)
    return path


def _axis(values: Sequence[Any]) -> tuple[list[float], list[str] | None]:
    """Positions on an axis: the numbers themselves, or the index of each distinct value (with
    its labels) for a choice of words or sections."""
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return [float(v) for v in values], None
    names = list(dict.fromkeys(repr(v) if not isinstance(v, str) else v for v in values))
    index = {n: i for i, n in enumerate(names)}
    return [float(index[repr(v) if not isinstance(v, str) else v]) for v in values], names


def plot_metric_vs_keys(
    groups: Mapping[str, Sequence[Mapping[str, Any]]],
    ok: Mapping[str, Sequence[bool]],
    keys: Sequence[str],
    metric: str,
    bound: float | None,
    path: Path,
) -> Path:
    """``metric`` against each drawn key, a panel per key (three to a row), a colour per
    group: a filled dot a success, a hollow one a failure, a cross at the panel's top a run
    that did not complete."""
    n_cols = min(3, max(1, len(keys)))
    n_rows = max(1, math.ceil(len(keys) / n_cols))
    fig = Figure(figsize=(3.4 * n_cols + 0.4, 2.6 * n_rows + 0.9), layout="constrained")
    axes = fig.subplots(n_rows, n_cols, squeeze=False, sharey=True).ravel()
    logy = True
    for g, (group, rows) in enumerate(groups.items()):
        y = np.array([_value(row, metric) for row in rows])
        good = np.array(ok[group], dtype=bool)
        finite = np.isfinite(y)
        logy = logy and bool(np.all(y[finite] > 0))
        colour = f"C{g}"
        for c, key in enumerate(keys):
            ax = axes[c]
            x, names = _axis([row.get(key) for row in rows])
            xs = np.array(x)
            first = c == 0
            ax.plot(
                xs[good & finite],
                y[good & finite],
                "o",
                ms=3,
                color=colour,
                alpha=0.7,
                label=f"{group}: success ({int(np.sum(good))})" if first else None,
            )
            ax.plot(xs[~good & finite], y[~good & finite], "o", ms=3, mfc="none", mec=colour,
                    alpha=0.7, label=f"{group}: not ({int(np.sum(~good & finite))})"
                    if first else None)  # fmt: skip
            if np.any(~finite):
                ax.plot(xs[~finite], np.ones(int(np.sum(~finite))), "x", color=colour,
                        transform=ax.get_xaxis_transform(), clip_on=False,
                        label=f"{group}: did not complete ({int(np.sum(~finite))})"
                        if first else None)  # fmt: skip
            if names is not None:
                ax.set_xticks(range(len(names)), [n[:12] for n in names], fontsize=7)
    for c, ax in enumerate(axes):
        if c >= len(keys):
            ax.set_visible(False)
            continue
        if bound is not None:
            ax.axhline(bound, color="0.3", ls="--", lw=0.8)
        ax.set_xlabel(keys[c], fontsize=8)
        if c % n_cols == 0:
            ax.set_ylabel(metric, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3, which="both")
    if logy and metric.startswith("tracking"):
        axes[0].set_yscale("log")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center",
               ncols=min(3, 3 * len(groups)), fontsize=7)  # fmt: skip
    fig.suptitle(
        "Monte Carlo: each sample's metric against its drawn values"
        + (f" (bound {bound:g} dashed)" if bound is not None else ""),
        fontsize=9,
    )
    fig.savefig(path, dpi=_DPI)
    return path
