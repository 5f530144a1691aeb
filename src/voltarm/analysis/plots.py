"""The paper's figures of a run (PNG, matplotlib), drawn from a :class:`SimResult` only.

- ``voltages.png``: motor voltages over time (paper Figs. 2 and 6);
- ``path_xy.png``: desired and actual path in the XY plane (Figs. 3 and 7);
- ``z.png``: desired and actual z over time (Fig. 4);
- ``consequents.png``: the adapted consequents ``ybar`` over time (Fig. 5);
- ``tracking_error.png``: the task error norm over time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from voltarm.analysis.metrics import error_norm
from voltarm.sim import SimResult

_DPI = 120


def _title(result: SimResult, what: str) -> str:
    name = result.meta.get("experiment") or result.meta.get("robot", "")
    return f"{what} ({name})" if name else what


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=_DPI)
    return path


def plot_voltages(result: SimResult, path: Path) -> Path:
    """Applied motor voltages, one panel per motor, with the amplifier limits and ``phi``."""
    t, v = result.t, result["v"]
    n = v.shape[1]
    names = result.meta.get("joint_names", [f"motor {i + 1}" for i in range(n)])
    v_max = np.asarray(result.meta.get("v_max", [np.nan] * n), dtype=float)
    phi = result["phi"] if "phi" in result else np.zeros_like(v)
    fig = Figure(figsize=(8, 1.9 * n + 0.8), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for i, ax in enumerate(axes):
        ax.plot(t, v[:, i], lw=1.0, color=f"C{i}", label=f"v{i + 1} ({names[i]})")
        if np.any(phi[:, i]):
            ax.plot(t, phi[:, i], lw=0.8, color="0.4", ls=":", label=f"disturbance phi{i + 1}")
        for s in (1, -1):
            ax.axhline(s * v_max[i], color="0.6", lw=0.8, ls="--")
        ax.set_ylabel("voltage [V]")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(_title(result, "Motor voltages (control efforts)"))
    return _save(fig, path)


def plot_path_xy(result: SimResult, path: Path) -> Path:
    """Desired and actual task path in the XY plane."""
    xd, x = result["X_d"], result["X"]
    fig = Figure(figsize=(6, 6), layout="constrained")
    ax = fig.subplots()
    ax.plot(xd[:, 0], xd[:, 1], "k--", lw=1.2, label="desired")
    ax.plot(x[:, 0], x[:, 1], color="C3", lw=1.0, label="actual")
    ax.plot(x[0, 0], x[0, 1], "o", color="C3", ms=5, label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    ax.set_title(_title(result, "Tracking in the XY plane"))
    return _save(fig, path)


def plot_z(result: SimResult, path: Path) -> Path:
    """Desired and actual z over time."""
    t, xd, x = result.t, result["X_d"], result["X"]
    fig = Figure(figsize=(8, 3.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, xd[:, 2], "k--", lw=1.2, label="desired z")
    ax.plot(t, x[:, 2], color="C3", lw=1.0, label="actual z")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("z [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    ax.set_title(_title(result, "Tracking along the z axis"))
    return _save(fig, path)


def plot_consequents(result: SimResult, path: Path) -> Path:
    """The consequents ``ybar_i^l`` over time, one panel per motor, one line per rule."""
    t, ybar = result.t, result["ybar"]
    n, n_rules = ybar.shape[1], ybar.shape[2]
    fig = Figure(figsize=(8, 1.9 * n + 0.8), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    k = n_rules.bit_length() - 1
    for i, ax in enumerate(axes):
        for rule in range(n_rules):
            label = "".join("P" if (rule >> (k - 1 - j)) & 1 else "N" for j in range(k))
            ax.plot(t, ybar[:, i, rule], lw=0.9, label=label)
        ax.set_ylabel(f"ybar motor {i + 1} [V]")
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="outside lower center", fontsize=7, ncol=min(n_rules, 8),
        title="rule: sets of (e, ed, edd)", title_fontsize=8,
    )  # fmt: skip
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(_title(result, "Adaptation of the consequents (eq. 29)"))
    return _save(fig, path)


def plot_tracking_error(result: SimResult, path: Path) -> Path:
    """The task error norm over time, logarithmic."""
    t, err = result.t, error_norm(result)
    fig = Figure(figsize=(8, 3.5), layout="constrained")
    ax = fig.subplots()
    ax.semilogy(t, np.maximum(err, 1e-12), color="C0", lw=1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("||X_d - X|| [m]")
    ax.grid(alpha=0.3, which="both")
    ax.set_title(_title(result, "Task-space tracking error"))
    return _save(fig, path)


def write_figures(result: SimResult, folder: str | Path) -> list[Path]:
    """Write every figure the result supports into ``folder``; return the files written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if len(result) == 0:
        return []
    written = [plot_voltages(result, folder / "voltages.png")]
    if "X" in result:
        written += [
            plot_path_xy(result, folder / "path_xy.png"),
            plot_z(result, folder / "z.png"),
            plot_tracking_error(result, folder / "tracking_error.png"),
        ]
    if "ybar" in result:
        written.append(plot_consequents(result, folder / "consequents.png"))
    return written
