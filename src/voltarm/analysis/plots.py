"""The figures of a study (PNG, matplotlib): the runs of a comparison overlaid, a sweep's
metrics against its keys, a tuning's search. A run's own figures are in
:mod:`voltarm.analysis.figures` (:func:`write_figures` is re-exported here, where it was)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from voltarm.analysis.figures import FigureStyle, log_floor, write_figures
from voltarm.analysis.metrics import error_norm
from voltarm.sim import SimResult

__all__ = ["FigureStyle", "plot_overlays", "plot_search", "plot_sweep", "search_figure",
           "write_figures"]  # fmt: skip

_DPI = 120


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=_DPI)
    return path


#: The line of a run in an overlay, by its status: a diverged run dashed, a failed one dotted.
STATUS_LINES = {"completed": "-", "diverged": "--", "failed": ":"}
#: The error axis of the overlays starts below the smallest error from this time on [s]
#: (``monitor.settle_time``'s default).
SETTLE_TIME = 0.1


def plot_overlays(
    results: dict[str, SimResult],
    folder: Path,
    scenario: str,
    statuses: dict[str, str] | None = None,
) -> list[Path]:
    """Overlay figures of several runs of one scenario: tracking error [mm, log axis] and motor
    voltages. A diverged run is drawn dashed, a failed one dotted, each labelled with its
    status."""
    folder.mkdir(parents=True, exist_ok=True)
    statuses = statuses or {}

    def label(name: str) -> str:
        status = statuses.get(name, "completed")
        return name if status == "completed" else f"{name} ({status})"

    def style(name: str) -> str:
        return STATUS_LINES.get(statuses.get(name, "completed"), ":")

    fig = Figure(figsize=(8, 3.8), layout="constrained")
    ax = fig.subplots()
    drawn = []
    for name, result in results.items():
        if len(result):  # log: runs far apart in error stay readable; a zero error left out
            err = 1e3 * error_norm(result)
            drawn.append((result.t, err))
            ax.semilogy(result.t, np.where(err > 0, err, np.nan), style(name), lw=1.0,
                        label=label(name))  # fmt: skip
    bottom = log_floor(drawn, SETTLE_TIME)
    if bottom is not None:
        ax.set_ylim(bottom=bottom)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("||X_d - X|| [mm]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"Tracking error, {scenario}")
    paths = [_save(fig, folder / f"error_{scenario}.png")]
    n = max((r["v"].shape[1] for r in results.values() if len(r)), default=1)
    fig = Figure(figsize=(8, 1.9 * n + 0.8), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for name, result in results.items():
        if not len(result):
            continue
        for i, ax in enumerate(axes):
            ax.plot(result.t, result["v"][:, i], style(name), lw=0.8, label=label(name))
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"v{i + 1} [V]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Motor voltages, {scenario}")
    paths.append(_save(fig, folder / f"voltage_{scenario}.png"))
    return paths


SWEEP_METRICS = ("tracking_rms_last_half_m", "voltage_max_abs_v", "saturation_fraction", "energy_j")


def plot_sweep(rows: list[dict[str, Any]], keys: list[str], folder: Path) -> list[Path]:
    """Each metric against the swept values: a line per value of the second key (one or two
    keys), and a heat map when two keys are swept. A diverged point is drawn as a hollow red
    circle (its value, where it has one), a failed point as a red cross on the axis; the legend
    counts them. They are left blank in the heat map."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []

    def value(row: dict[str, Any], metric: str) -> float:
        v = row.get(metric)
        if row.get("status") == "completed" and isinstance(v, int | float):
            return float(v)
        return float("nan")

    for metric in SWEEP_METRICS:
        fig = Figure(figsize=(7, 4.2), layout="constrained")
        ax = fig.subplots()
        x_key = keys[0]
        groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
        for row in rows:
            groups.setdefault(tuple(row.get(k) for k in keys[1:]), []).append(row)
        for group, members in groups.items():
            members = sorted(members, key=lambda r: float(r[x_key]))
            label = ", ".join(f"{k} = {g}" for k, g in zip(keys[1:], group, strict=True))
            ax.plot([float(r[x_key]) for r in members], [value(r, metric) for r in members],
                    "o-", ms=3, label=label or None)  # fmt: skip
        marked = False
        diverged = [r for r in rows if r.get("status") == "diverged"]
        failed = [r for r in rows if r.get("status") not in ("completed", "diverged")]
        if diverged:
            ys = [float(r[metric]) if isinstance(r.get(metric), int | float) else np.nan
                  for r in diverged]  # fmt: skip
            ax.plot([float(r[x_key]) for r in diverged], ys, "o", mfc="none", mec="red", ms=7,
                    label=f"diverged ({len(diverged)})")  # fmt: skip
            marked = True
        if failed:
            ax.plot([float(r[x_key]) for r in failed], [0.0] * len(failed), "x", color="red",
                    ms=7, transform=ax.get_xaxis_transform(), clip_on=False,
                    label=f"failed ({len(failed)})")  # fmt: skip
            marked = True
        ax.set_xlabel(x_key)
        ax.set_ylabel(metric)
        if metric.startswith("tracking"):
            ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
        if len(groups) > 1 or marked:
            ax.legend(fontsize=7)
        paths.append(_save(fig, folder / f"{metric}.png"))
        if len(keys) == 2:
            xs = sorted({float(r[keys[0]]) for r in rows})
            ys = sorted({float(r[keys[1]]) for r in rows})
            grid = np.full((len(ys), len(xs)), np.nan)
            for r in rows:
                grid[ys.index(float(r[keys[1]])), xs.index(float(r[keys[0]]))] = value(r, metric)
            fig = Figure(figsize=(7, 4.2), layout="constrained")
            ax = fig.subplots()
            data = np.log10(grid) if metric.startswith("tracking") else grid
            image = ax.imshow(data, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
            ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
            ax.set_xlabel(keys[0])
            ax.set_ylabel(keys[1])
            bar = fig.colorbar(image, ax=ax)
            bar.set_label(f"log10 {metric}" if metric.startswith("tracking") else metric)
            paths.append(_save(fig, folder / f"{metric}_heatmap.png"))
    return paths


def plot_search(rows: list[dict[str, Any]], path: Path, title: str = "Search") -> Path:
    """:func:`search_figure` written to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return _save(search_figure(rows, title), path)


def search_figure(rows: list[dict[str, Any]], title: str = "Search") -> Figure:
    """The objective of every trial of a tuning (failed runs marked) and the best so far, on a
    log scale, the legend outside the axes (a failed run's penalty is the highest point, where
    a legend inside would hide it); trials without a value (interrupted) are left out."""
    fig = Figure(figsize=(8, 4.2), layout="constrained")
    ax = fig.subplots()
    done = [r for r in rows if r.get("value") is not None]
    ok = [r for r in done if r.get("status") == "completed"]
    bad = [r for r in done if r.get("status") != "completed"]
    ax.plot([r["number"] for r in ok], [r["value"] for r in ok], "o", ms=4, color="C0",
            label="trial")  # fmt: skip
    if bad:
        ax.plot([r["number"] for r in bad], [r["value"] for r in bad], "x", ms=6, color="C3",
                label="failed run (penalty)")  # fmt: skip
    start = [r for r in done if r.get("start")]
    if start:
        ax.plot([r["number"] for r in start], [r["value"] for r in start], "s", ms=8,
                mfc="none", color="k", label="starting config")  # fmt: skip
    if done:
        ordered = sorted(done, key=lambda r: r["number"])
        best = np.minimum.accumulate([float(r["value"]) for r in ordered])
        ax.step([r["number"] for r in ordered], best, where="post", color="C1", lw=1.5,
                label="best so far")  # fmt: skip
    ax.set_yscale("log")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("trial")
    ax.set_ylabel("objective [m]")
    ax.grid(alpha=0.3, which="both")
    fig.legend(loc="outside right upper", fontsize=8)
    ax.set_title(title)
    return fig
