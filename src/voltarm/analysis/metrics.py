"""Summary metrics of a run, computed from its :class:`~voltarm.sim.SimResult` only."""

from __future__ import annotations

from typing import Any

import numpy as np

from voltarm.sim import SimResult

#: Metric -> (description, unit), in the order of the summary table.
METRICS: dict[str, tuple[str, str]] = {
    "tracking_rms_m": ("RMS of the task error norm, whole run", "m"),
    "tracking_rms_last_half_m": ("RMS of the task error norm, second half", "m"),
    "tracking_max_last_half_m": ("max of the task error norm, second half", "m"),
    "voltage_max_abs_v": ("max |commanded voltage|, whole run", "V"),
    "voltage_max_abs_after_100ms_v": ("max |commanded voltage| after t = 0.1 s", "V"),
    "saturation_fraction": ("share of ticks with a motor at the limit", "-"),
    "energy_j": ("energy supplied, integral of v . I", "J"),
    "steps": ("controller ticks simulated", "-"),
    "wall_time_s": ("wall time of the simulation loop", "s"),
}


def error_norm(result: SimResult) -> np.ndarray:
    """``||X_d - X||`` at every tick [m]."""
    if "e" in result:
        return np.linalg.norm(result["e"], axis=1)
    return np.linalg.norm(result["X_d"] - result["X"], axis=1)


def summary(result: SimResult) -> dict[str, Any]:
    """The metrics of :data:`METRICS` (plus the run's status).

    The second half is the ticks from ``N // 2`` on. ``energy_j`` integrates the applied voltage
    (held over each period) times the current, trapezoidal in the current within each period.
    """
    n_ticks = len(result)
    T = result.sampling_period
    out: dict[str, Any] = {"status": result.meta.get("status", "completed")}
    if n_ticks == 0:
        return out | {"steps": 0, "wall_time_s": float(result.meta.get("wall_time_s", 0.0))}
    err = error_norm(result)
    half = err[n_ticks // 2 :]
    v_cmd = result["v_cmd"]
    v_max = np.asarray(result.meta["v_max"], dtype=float)
    current = result["I"]
    n = current.shape[1]
    i_next = np.vstack([current[1:], result.final_state[2 * n :][None, :]])
    late = result.t >= 0.1
    out.update(
        {
            "tracking_rms_m": float(np.sqrt(np.mean(err**2))),
            "tracking_rms_last_half_m": float(np.sqrt(np.mean(half**2))),
            "tracking_max_last_half_m": float(np.max(half)),
            "voltage_max_abs_v": float(np.max(np.abs(v_cmd))),
            "voltage_max_abs_after_100ms_v": (
                float(np.max(np.abs(v_cmd[late]))) if late.any() else float("nan")
            ),
            "saturation_fraction": float(np.mean(np.any(np.abs(v_cmd) >= v_max, axis=1))),
            "energy_j": float(np.sum(result["v"] * 0.5 * (current + i_next)) * T),
            "steps": int(n_ticks),
            "wall_time_s": float(result.meta.get("wall_time_s", 0.0)),
        }
    )
    return out


def format_table(metrics: dict[str, Any]) -> str:
    """A plain-text table of the metrics, one per line, with units."""
    rows = []
    for key, (desc, unit) in METRICS.items():
        if key not in metrics:
            continue
        value = metrics[key]
        shown = f"{value:d}" if isinstance(value, int) else f"{value:.4g}"
        rows.append(f"  {key:<32}{shown:>12}  {unit:<3} {desc}")
    width = max((len(r) for r in rows), default=40)
    line = "-" * width
    return "\n".join([line, *rows, line])
