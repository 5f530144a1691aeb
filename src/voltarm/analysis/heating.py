"""The heating figure of a study: winding temperature, armature resistance and tracking error
over time, one line per run (``motors.thermal``; ``voltarm compare`` draws it for every scenario
whose runs recorded ``temperature``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from voltarm.analysis.metrics import error_norm
from voltarm.analysis.plots import STATUS_LINES
from voltarm.sim import SimResult


def resistance_ratio(result: SimResult) -> np.ndarray:
    """``R(T) / R`` per tick and joint, ``1 + tempcoef (T - reftemp)`` (docs/model.md,
    Heating), from the record's ``temperature`` and the thermal model in its metadata."""
    drive = result.meta.get("drive") or {}
    tempcoef = np.asarray(drive.get("tempcoef", 0.0039), dtype=float)
    reftemp = np.asarray(drive.get("reftemp", 25.0), dtype=float)
    return np.asarray(1.0 + tempcoef * (result["temperature"] - reftemp))


def hottest_joint(results: dict[str, SimResult]) -> int:
    """The joint whose winding gets hottest in any of the runs."""
    peaks = [np.max(r["temperature"], axis=0) for r in results.values() if len(r)]
    return int(np.argmax(np.max(peaks, axis=0)))


def plot_heating(
    results: dict[str, SimResult],
    path: Path,
    statuses: dict[str, str] | None = None,
    title: str | None = None,
) -> Path:
    """Three panels over time [min]: the hottest joint's winding temperature [°C], its
    resistance ``R(T)/R`` [%], and the tracking error [mm], each run one line (a diverged run
    dashed, a failed one dotted)."""
    statuses = statuses or {}
    runs = {name: r for name, r in results.items() if len(r) and "temperature" in r}
    joint = hottest_joint(runs)
    names = next(iter(runs.values())).meta.get("joint_names") or []
    label_joint = names[joint] if joint < len(names) else f"joint {joint + 1}"
    fig = Figure(figsize=(7.5, 6.4), layout="constrained")
    temp_ax, res_ax, err_ax = fig.subplots(3, 1, sharex=True)
    for name, result in runs.items():
        style = STATUS_LINES.get(statuses.get(name, "completed"), ":")
        minutes = result.t / 60.0
        temp_ax.plot(minutes, result["temperature"][:, joint], style, lw=1.2, label=name)
        res_ax.plot(minutes, 100.0 * resistance_ratio(result)[:, joint], style, lw=1.2)
        err_ax.plot(minutes, 1e3 * error_norm(result), style, lw=0.8)
    temp_ax.set_ylabel(f"winding of {label_joint} [°C]")
    res_ax.set_ylabel("R(T) / R(25 °C) [%]")
    err_ax.set_ylabel("||X_d - X|| [mm]")
    err_ax.set_xlabel("time [min]")
    for ax in (temp_ax, res_ax, err_ax):
        ax.grid(alpha=0.3)
    temp_ax.legend(loc="lower right", fontsize=8)
    if title:
        fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    return path
