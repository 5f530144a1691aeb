"""Chosen signals of several records overlaid in one figure (``voltarm plot``), drawn from
:class:`~voltarm.sim.SimResult` records only.

Each signal gets a panel per component (``e``: e1, e2, e3), or one panel of its norm (with
``norm``, or when it has more than :data:`MAX_COMPONENTS` components, as the consequents
``ybar`` do); every record is one colour across the panels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from voltarm.sim import SIGNAL_UNITS, SimResult

#: A signal with more components than this is drawn as its norm.
MAX_COMPONENTS = 6
_DPI = 120


def _columns(result: SimResult, name: str) -> np.ndarray:
    """The signal as rows x components (a vector of scalars as one column)."""
    array = np.asarray(result[name], dtype=float)
    return array.reshape(array.shape[0], -1)


def _panels(
    records: Sequence[tuple[str, SimResult]], signals: Sequence[str], norm: bool
) -> list[tuple[str, str, int | None]]:
    """``(signal, axis label, component or None for the norm)`` of every panel."""
    panels: list[tuple[str, str, int | None]] = []
    for name in signals:
        width = max(_columns(r, name).shape[1] for _, r in records)
        unit = SIGNAL_UNITS.get(name, "")
        suffix = f" [{unit}]" if unit else ""
        if norm or width > MAX_COMPONENTS or width == 1:
            label = f"|{name}|{suffix}" if width > 1 else f"{name}{suffix}"
            panels.append((name, label, None if width > 1 else 0))
        else:
            panels.extend((name, f"{name}{i + 1}{suffix}", i) for i in range(width))
    return panels


def plot_signals(
    records: Sequence[tuple[str, SimResult]],
    signals: Sequence[str],
    path: Path,
    norm: bool = False,
    title: str = "",
) -> Path:
    """Overlay ``signals`` of ``records`` (label, record) against time into ``path``.

    Args:
        records: The records and their legend labels.
        signals: Signal names every record has.
        path: The figure file (its suffix says the format: png, pdf, svg).
        norm: Draw each vector signal's norm instead of its components.
        title: The figure's title.
    """
    panels = _panels(records, signals, norm)
    fig = Figure(figsize=(8, 1.7 * len(panels) + 1.0), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (name, label, component) in zip(axes, panels, strict=True):
        for i, (legend, result) in enumerate(records):
            columns = _columns(result, name)
            if component is None:
                y = np.linalg.norm(columns, axis=1)
            elif component < columns.shape[1]:
                y = columns[:, component]
            else:
                continue
            ax.plot(
                result.t, y, lw=1.0, color=f"C{i % 10}", label=legend if ax is axes[0] else None
            )
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    legend_columns = min(3, max(1, math.ceil(len(records) / 8)))
    fig.legend(loc="outside lower center", ncols=legend_columns, fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=_DPI)
    return path
