"""The figures of one run (matplotlib), drawn from a :class:`SimResult` only, in the formats and
style of :class:`FigureStyle` (``outputs.figure_format``, ``figure_titles``, ``error_axis``).

- ``voltages``: motor voltages over time, with the amplifier's limits (paper Figs. 2 and 6);
- ``path_xy``: desired and actual path in the XY plane [m] (Figs. 3 and 7);
- ``z``: desired and actual z over time [mm] (Fig. 4);
- ``consequents``: the adapted consequents ``ybar`` over time (Fig. 5);
- ``tracking_error``: the norm of the position error [mm];
- ``task_error``: each task coordinate's error [mm; mrad for an orientation];
- ``estimator``: the estimator's output ``f`` and the lumped uncertainty ``psi`` it learns [V];
- ``currents``: the armature currents [A]; ``joints``: the joint positions [rad or m].

Errors are in millimetres on a linear axis unless the style asks for a logarithmic one (which
then leaves out the ticks of zero error rather than putting them at a floor, and starts at the
decade below the smallest error after the settle time). Each figure is
written once per format, with the files' dates left out (PDF, SVG): the same record gives the
same files.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from voltarm.analysis.metrics import error_norm
from voltarm.sim import SimResult

#: The formats a figure may be written in.
FORMATS = ("png", "pdf", "svg")
Titles = Literal["plain", "run", "none"]
ErrorAxis = Literal["linear", "log"]
#: Resolution of the PNG files [dots per inch].
PNG_DPI = 120
#: What each format's file leaves out so that it does not change from one drawing to the next.
_NO_DATE: dict[str, dict[str, Any]] = {"png": {}, "pdf": {"CreationDate": None},
                                       "svg": {"Date": None}}  # fmt: skip
#: Text as TrueType in a PDF (a paper's submission system refuses Type 3 fonts); the SVG's ids
#: from a fixed salt (else random: the same figure, another file).
_RC: dict[str, Any] = {"pdf.fonttype": 42, "ps.fonttype": 42, "svg.hashsalt": "voltarm"}


@dataclass(frozen=True)
class FigureStyle:
    """How the figures of a run are written.

    Attributes:
        formats: The file formats, each of :data:`FORMATS` (one file per figure and format).
        titles: ``plain``: what each figure shows; ``run``: followed by the run's name;
            ``none``: no titles (a paper's captions say it).
        error_axis: ``linear`` or ``log`` (the error figures' vertical axis).
    """

    formats: tuple[str, ...] = ("png",)
    titles: Titles = "plain"
    error_axis: ErrorAxis = "linear"

    def __post_init__(self) -> None:
        bad = [f for f in self.formats if f not in FORMATS]
        if bad or not self.formats:
            raise ValueError(f"figure formats {list(self.formats)}: each one of {list(FORMATS)}")


def _title(result: SimResult, what: str, style: FigureStyle) -> str | None:
    if style.titles == "none":
        return None
    name = result.meta.get("experiment") or result.meta.get("robot", "")
    return f"{what} ({name})" if style.titles == "run" and name else what


def _suptitle(fig: Figure, result: SimResult, what: str, style: FigureStyle) -> None:
    text = _title(result, what, style)
    if text:
        fig.suptitle(text)


def _axes_title(ax: Axes, result: SimResult, what: str, style: FigureStyle) -> None:
    text = _title(result, what, style)
    if text:
        ax.set_title(text)


def _panels(n: int, height: float = 1.9) -> tuple[Figure, Any]:
    fig = Figure(figsize=(8, height * n + 0.8), layout="constrained")
    return fig, fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]


def _joint_names(result: SimResult, n: int) -> list[str]:
    names = result.meta.get("joint_names")
    return list(names) if isinstance(names, list) and len(names) == n else [
        f"joint {i + 1}" for i in range(n)]  # fmt: skip


def log_floor(runs: Sequence[tuple[np.ndarray, np.ndarray]], settle: float) -> float | None:
    """The bottom of a logarithmic error axis: the power of ten at or below the smallest
    positive error from ``settle`` [s] on (before, an error of 1e-13 at the first ticks would
    stretch the axis over a dozen decades of nothing), of ``runs`` of ``(t, error)``; None
    without one."""
    late = [err[(t >= settle) & (err > 0)] for t, err in runs]
    late = [e for e in late if e.size]
    if not late:
        return None
    return float(10.0 ** np.floor(np.log10(min(float(e.min()) for e in late))))


def _error_axis(ax: Axes, style: FigureStyle, result: SimResult | None = None) -> None:
    if style.error_axis == "log":
        ax.set_yscale("log")
        if result is not None:
            drawn = [np.asarray(line.get_ydata(), dtype=float) for line in ax.lines]
            bottom = log_floor([(result.t, d) for d in drawn], _settle_time(result))
            if bottom is not None:
                ax.set_ylim(bottom=bottom)
    ax.grid(alpha=0.3, which="both")


def _error_values(values: np.ndarray, style: FigureStyle) -> np.ndarray:
    """The errors as drawn: signed on a linear axis; their size on a log axis, zero left out."""
    if style.error_axis == "linear":
        return values
    size = np.abs(values)
    return np.where(size > 0, size, np.nan)


def _motor_panels(
    result: SimResult, signal: str, symbol: str, ylabel: str, what: str, style: FigureStyle,
    height: float = 1.9, extra: Callable[[int, Axes], None] | None = None,
) -> Figure:  # fmt: skip
    """One panel per motor of the record's ``signal``, labelled ``symbol<i> (joint)``;
    ``extra(i, ax)`` draws more on panel i before its legend."""
    t, values = result.t, result[signal]
    n = values.shape[1]
    names = _joint_names(result, n)
    fig, axes = _panels(n, height)
    for i, ax in enumerate(axes):
        ax.plot(t, values[:, i], lw=1.0, color=f"C{i}", label=f"{symbol}{i + 1} ({names[i]})")
        if extra is not None:
            extra(i, ax)
        ax.set_ylabel(ylabel)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    _suptitle(fig, result, what, style)
    return fig


def voltages(result: SimResult, style: FigureStyle) -> Figure:
    """Applied motor voltages, one panel per motor, with the amplifier limits and ``phi``."""
    v = result["v"]
    v_max = np.asarray(result.meta.get("v_max", [np.nan] * v.shape[1]), dtype=float)
    phi = result["phi"] if "phi" in result else np.zeros_like(v)

    def limits(i: int, ax: Axes) -> None:
        if np.any(phi[:, i]):
            ax.plot(result.t, phi[:, i], lw=0.8, color="0.4", ls=":",
                    label=f"disturbance phi{i + 1}")  # fmt: skip
        for s in (1, -1):
            ax.axhline(s * v_max[i], color="0.6", lw=0.8, ls="--")

    return _motor_panels(result, "v", "v", "voltage [V]", "Motor voltages (control efforts)",
                         style, extra=limits)  # fmt: skip


def currents(result: SimResult, style: FigureStyle) -> Figure:
    """Armature currents, one panel per motor."""
    return _motor_panels(result, "I", "I", "current [A]", "Armature currents", style, 1.6)


def windings(result: SimResult, style: FigureStyle) -> Figure:
    """Winding temperatures (``motors.thermal``), all motors on one axis, with the temperature
    that stops or flags the run (``monitor.max_winding_temperature``) when there is one."""
    t, temp = result.t, result["temperature"]
    names = _joint_names(result, temp.shape[1])
    fig = Figure(figsize=(7.0, 3.2), layout="constrained")
    ax = fig.add_subplot()
    for i in range(temp.shape[1]):
        ax.plot(t, temp[:, i], lw=1.2, color=f"C{i}", label=f"T{i + 1} ({names[i]})")
    limit = (result.meta.get("monitor") or {}).get("max_winding_temperature")
    if limit is not None:
        ax.axhline(float(limit), color="k", ls="--", lw=0.8,
                   label="monitor.max_winding_temperature")  # fmt: skip
    ax.set_xlabel("time [s]")
    ax.set_ylabel("winding temperature [°C]")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    _axes_title(ax, result, "Winding temperatures", style)
    return fig


def joints(result: SimResult, style: FigureStyle) -> Figure:
    """Joint positions, one panel per joint, in rad or m (``meta["joint_units"]``)."""
    t, q = result.t, result["q"]
    n = q.shape[1]
    names = _joint_names(result, n)
    units = result.meta.get("joint_units")
    units = list(units) if isinstance(units, list) and len(units) == n else ["rad or m"] * n
    fig, axes = _panels(n, 1.6)
    for i, ax in enumerate(axes):
        ax.plot(t, q[:, i], lw=1.0, color=f"C{i}", label=names[i])
        ax.set_ylabel(f"q{i + 1} [{units[i]}]")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    _suptitle(fig, result, "Joint positions", style)
    return fig


def path_xy(result: SimResult, style: FigureStyle) -> Figure:
    """Desired and actual task path in the XY plane [m]."""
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
    _axes_title(ax, result, "Tracking in the XY plane", style)
    return fig


def z_over_time(result: SimResult, style: FigureStyle) -> Figure:
    """Desired and actual z over time [mm], the tick labels without an offset."""
    t, xd, x = result.t, result["X_d"], result["X"]
    fig = Figure(figsize=(8, 3.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, 1e3 * xd[:, 2], "k--", lw=1.2, label="desired z")
    ax.plot(t, 1e3 * x[:, 2], color="C3", lw=1.0, label="actual z")
    ax.ticklabel_format(axis="y", style="plain", useOffset=False)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("z [mm]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    _axes_title(ax, result, "Tracking along the z axis", style)
    return fig


def tracking_error(result: SimResult, style: FigureStyle) -> Figure:
    """The norm of the position error over time [mm] (:func:`error_norm`)."""
    fig = Figure(figsize=(8, 3.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(result.t, _error_values(1e3 * error_norm(result), style), color="C0", lw=1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("||X_d - X|| [mm]")
    _error_axis(ax, style, result)
    _axes_title(ax, result, "Task-space tracking error", style)
    return fig


def task_error(result: SimResult, style: FigureStyle) -> Figure:
    """Each task coordinate's error over time, one panel each: positions in mm, the
    orientation of a pose task (``log3(R_d R^T)``) in mrad."""
    e = result["e"]
    m = e.shape[1]
    task = result.meta.get("task") or {}
    labels = task.get("labels") if isinstance(task, dict) else None
    labels = list(labels) if isinstance(labels, list) and len(labels) == m else [
        f"e{i + 1}" for i in range(m)]  # fmt: skip
    fig, axes = _panels(m, 1.5)
    for i, ax in enumerate(axes):
        angular = str(labels[i]).startswith("r")
        unit = "mrad" if angular else "mm"
        sign = "|e_{}|" if style.error_axis == "log" else "e_{}"
        ax.plot(result.t, _error_values(1e3 * e[:, i], style), lw=1.0, color=f"C{i}")
        ax.set_ylabel(f"{sign.format(labels[i])} [{unit}]")
        _error_axis(ax, style, result)
    axes[-1].set_xlabel("time [s]")
    _suptitle(fig, result, "Task error per coordinate", style)
    return fig


def consequents(result: SimResult, style: FigureStyle) -> Figure:
    """The consequents ``ybar_i^l`` over time, one panel per motor, one line per rule."""
    t, ybar = result.t, result["ybar"]
    n, n_rules = ybar.shape[1], ybar.shape[2]
    fig, axes = _panels(n)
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
    _suptitle(fig, result, "Adaptation of the consequents (eq. 29)", style)
    return fig


def _settle_time(result: SimResult) -> float:
    monitor = result.meta.get("monitor")
    value = monitor.get("settle_time") if isinstance(monitor, dict) else None
    return float(value) if isinstance(value, int | float) else 0.1


def estimator(result: SimResult, style: FigureStyle) -> Figure:
    """The estimator's output ``f`` and (where recorded) the lumped uncertainty ``psi`` it is
    meant to learn, one panel per motor [V]. The vertical axis holds all of ``f`` and ``psi``
    from the settle time on (``monitor.settle_time``); where ``psi`` leaves it before (its
    swings while the currents build up), its label says so."""
    t, f = result.t, result["f"]
    psi = result.signals.get("psi")
    n = f.shape[1]
    settle = _settle_time(result)
    late = t >= settle if np.any(t >= settle) else np.ones(t.shape, dtype=bool)
    fig, axes = _panels(n)
    for i, ax in enumerate(axes):
        if psi is not None:
            shown = np.concatenate([f[:, i], psi[late, i]])
            lo, hi = float(np.nanmin(shown)), float(np.nanmax(shown))
            pad = 0.05 * (hi - lo) or 0.5
            clipped = bool(np.any((psi[:, i] < lo - pad) | (psi[:, i] > hi + pad)))
            note = f", clipped before {settle:g} s" if clipped else ""
            ax.plot(t, psi[:, i], color="k", lw=3.0, alpha=0.3,
                    label=f"psi{i + 1} (plant{note})")  # fmt: skip
            if clipped:
                ax.set_ylim(lo - pad, hi + pad)
        ax.plot(t, f[:, i], color=f"C{i}", lw=0.9, label=f"f{i + 1} (estimator)")
        ax.set_ylabel("voltage [V]")
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    what = "Estimator output f and the lumped uncertainty psi" if psi is not None else (
        "Estimator output f")  # fmt: skip
    _suptitle(fig, result, what, style)
    return fig


#: Each figure: its file's name, what it needs in the record, the function that draws it.
FIGURES: tuple[tuple[str, tuple[str, ...], Callable[[SimResult, FigureStyle], Figure]], ...] = (
    ("voltages", ("v",), voltages),
    ("currents", ("I",), currents),
    ("windings", ("temperature",), windings),
    ("joints", ("q",), joints),
    ("path_xy", ("X", "X_d"), path_xy),
    ("z", ("X", "X_d"), z_over_time),
    ("tracking_error", ("X", "X_d"), tracking_error),
    ("task_error", ("e",), task_error),
    ("consequents", ("ybar",), consequents),
    ("estimator", ("f",), estimator),
)


def figure_names(result: SimResult) -> list[str]:
    """The names of the figures the record supports, in :data:`FIGURES`' order."""
    if len(result) == 0:
        return []
    return [name for name, needs, _ in FIGURES if all(k in result for k in needs)]


def save(fig: Figure, stem: Path, formats: Sequence[str]) -> list[Path]:
    """Write ``fig`` to ``stem.<format>`` for each format; return the files."""
    paths = []
    with mpl.rc_context(_RC):  # type: ignore[arg-type]
        for fmt in formats:
            path = stem.with_name(f"{stem.name}.{fmt}")
            fig.savefig(path, dpi=PNG_DPI, format=fmt, metadata=_NO_DATE[fmt])
            paths.append(path)
    return paths


def write_figures(
    result: SimResult, folder: str | Path, style: FigureStyle | None = None
) -> list[Path]:
    """Write every figure the result supports into ``folder``, each in every format of
    ``style`` (default: PNG, plain titles, linear error axes); return the files written."""
    style = style or FigureStyle()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    draw = {name: fn for name, _, fn in FIGURES}
    written: list[Path] = []
    for name in figure_names(result):
        written += save(draw[name](result, style), folder / name, style.formats)
    return written
