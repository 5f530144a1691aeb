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
    "orientation_rms_last_half_rad": ("RMS of the orientation error, second half", "rad"),
    "orientation_max_last_half_rad": ("max of the orientation error, second half", "rad"),
    "measured_tracking_rms_last_half_m": (
        "the same as the controller measured it (through the sensor)",
        "m",
    ),
    "measured_tracking_max_last_half_m": ("max of the measured error norm, second half", "m"),
    "sigma_min_min": ("smallest singular value of the task Jacobian", "m/rad"),
    "voltage_max_abs_v": ("max |commanded voltage|, whole run", "V"),
    "voltage_max_abs_after_100ms_v": ("max |commanded voltage| after t = 0.1 s", "V"),
    "voltage_ratio_max_after_100ms": ("max |commanded voltage| / v_max after t = 0.1 s", "-"),
    "saturation_fraction": ("share of ticks with a motor at the limit", "-"),
    "energy_j": ("energy supplied, integral of v . I", "J"),
    "winding_temperature_max_c": ("hottest winding temperature, whole run", "°C"),
    "overheated": ("a winding passed monitor.max_winding_temperature", "-"),
    "torque_limit_fraction": ("share of ticks with a motor at its torque limit", "-"),
    "current_limit_fraction": ("share of ticks with a motor at its current limit", "-"),
    "current_rate_limit_fraction": ("share of periods with a current at its rate limit", "-"),
    "steps": ("controller ticks simulated", "-"),
    "ticks_planned": ("controller ticks the run was to have", "-"),
    "wall_time_s": ("wall time of the simulation loop", "s"),
}


def _is_pose(result: SimResult) -> bool:
    task = result.meta.get("task") or {}
    return bool(task.get("type") == "pose")


def error_norm(result: SimResult, measured: bool = False) -> np.ndarray:
    """Norm of the tracked position error at every tick [m]: ``X_d - X`` on the task's axes
    (without the orientation part of a pose task), of the plant's true state (``e``; with
    ``measured``, what the controller measured through its sensor, ``e_measured``)."""
    name = "e_measured" if measured else "e"
    if name in result:
        e = result[name]
        return np.linalg.norm(e[:, :3] if _is_pose(result) else e, axis=1)
    return np.linalg.norm(result["X_d"] - result["X_measured" if measured else "X"], axis=1)


#: A metric over a window of the record needs at least this many rows in it (else ``null``):
#: a run stopped at its first tick has no tracking error to report, not 0 mm.
MIN_ROWS = 2


def _rms(values: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(values**2))) if values.shape[0] >= MIN_ROWS else None


def _max(values: np.ndarray) -> float | None:
    return float(np.max(values)) if values.shape[0] >= MIN_ROWS else None


def orientation_error_norm(result: SimResult) -> np.ndarray | None:
    """Norm of the orientation error of a pose task at every tick [rad], else None."""
    if not _is_pose(result) or "e" not in result:
        return None
    return np.linalg.norm(result["e"][:, 3:6], axis=1)


#: Defaults of the divergence thresholds (``monitor:`` of an experiment).
DIVERGENCE_DEFAULTS: dict[str, float] = {
    "saturation_max": 0.2,
    "settle_time": 0.1,
    "error_max_ratio": 1.0,
    "error_min": 0.01,
    "orientation_error_max": 0.2,
}

#: The statuses of a run: it ran its horizon and tracked, ran it but went unstable, or stopped.
STATUSES = ("completed", "diverged", "failed")


def path_size(result: SimResult) -> float:
    """The size of the desired path [m]: the largest distance between two of its points
    (computed on at most 2000 of them)."""
    X_d = np.asarray(result["X_d"], dtype=float)
    if X_d.shape[0] == 0:
        return 0.0
    step = max(1, X_d.shape[0] // 2000)
    pts = X_d[::step]
    pts = pts - pts.mean(axis=0)  # centred: the expanded form below then loses no digits
    # |a - b|^2 = |a|^2 + |b|^2 - 2 a.b: a 2000 x 2000 matrix, not the (2000, 2000, 3) array of
    # the differences (96 MB, 0.3 s per run)
    sq = np.einsum("ij,ij->i", pts, pts)
    d2 = sq[:, None] + sq[None, :] - 2.0 * (pts @ pts.T)
    return float(np.sqrt(max(float(np.max(d2)), 0.0)))


def divergence(result: SimResult, metrics: dict[str, Any]) -> str | None:
    """Why a run that finished its horizon counts as ``diverged``, or None if it does not.

    Thresholds come from ``result.meta["monitor"]`` (the experiment's ``monitor:`` section) or
    :data:`DIVERGENCE_DEFAULTS`: sustained saturation after the settle time, or an error in the
    second half far beyond the path's own size, or a non-finite metric.
    """
    limits = {**DIVERGENCE_DEFAULTS, **dict(result.meta.get("monitor") or {})}
    n_ticks = len(result)
    if n_ticks == 0:
        return None
    for key in ("tracking_rms_last_half_m", "tracking_max_last_half_m", "voltage_max_abs_v"):
        value = metrics.get(key)
        if value is not None and not np.isfinite(value):
            return f"{key} is not finite"
    v_cmd = result["v_cmd"]
    v_max = np.asarray(result.meta["v_max"], dtype=float)
    late = result.t >= float(limits["settle_time"])
    if late.any():
        share = float(np.mean(np.any(np.abs(v_cmd[late]) >= v_max, axis=1)))
        if share > float(limits["saturation_max"]):
            return (
                f"a motor sat at its voltage limit in {100 * share:.1f} % of the ticks after "
                f"t = {limits['settle_time']:g} s (monitor.saturation_max = "
                f"{100 * float(limits['saturation_max']):g} %): the loop chatters or diverges"
            )
    size = path_size(result)
    bound = max(float(limits["error_max_ratio"]) * size, float(limits["error_min"]))
    worst = metrics.get("tracking_max_last_half_m")
    if worst is not None and worst > bound:
        return (
            f"the task error reached {1e3 * worst:.4g} mm in the second half, beyond "
            f"{1e3 * bound:.4g} mm (monitor.error_max_ratio = {limits['error_max_ratio']:g} times "
            f"the path's size of {1e3 * size:.4g} mm, at least monitor.error_min = "
            f"{1e3 * float(limits['error_min']):g} mm)"
        )
    turned = metrics.get("orientation_max_last_half_rad")
    if turned is not None and turned > float(limits["orientation_error_max"]):
        return (
            f"the orientation error reached {turned:.4g} rad in the second half, beyond "
            f"monitor.orientation_error_max = {float(limits['orientation_error_max']):g} rad"
        )
    return None


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN or infinity),
    numpy scalars and arrays made plain."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


#: A current within this share of its limit is at the limit (the drive holds it there to
#: within an RK4 step).
AT_LIMIT = 1e-6


def drive_metrics(result: SimResult, i_next: np.ndarray) -> dict[str, Any]:
    """The windings' and the drive limits' metrics of :data:`METRICS`, for the features the
    run's plant has (``meta["drive"]``, the ``temperature`` signal): the hottest winding, and
    the share of ticks with some motor at each limit (``|Km I| >= torque``, ``|I| >= current``
    within :data:`AT_LIMIT`; for the rate, ``|I_{k+1} - I_k|`` over the record period at the
    rate limit); with ``monitor.max_winding_temperature``, ``overheated``."""
    out: dict[str, Any] = {}
    if "temperature" in result:
        out["winding_temperature_max_c"] = float(np.max(result["temperature"]))
        limit = (result.meta.get("monitor") or {}).get("max_winding_temperature")
        if limit is not None:
            out["overheated"] = bool(out["winding_temperature_max_c"] > float(limit))
    drive = result.meta.get("drive") or {}
    current = np.abs(result["I"])
    near = 1.0 - AT_LIMIT
    if "torque" in drive:
        torque = current * np.asarray(drive["Km"], dtype=float)
        at = torque >= near * np.asarray(drive["torque"], dtype=float)
        out["torque_limit_fraction"] = float(np.mean(np.any(at, axis=1)))
    if "current" in drive:
        at = current >= near * np.asarray(drive["current"], dtype=float)
        out["current_limit_fraction"] = float(np.mean(np.any(at, axis=1)))
    if "current_rate" in drive:
        rate = np.abs(i_next - result["I"]) / result.record_period
        at = rate >= near * np.asarray(drive["current_rate"], dtype=float)
        out["current_rate_limit_fraction"] = float(np.mean(np.any(at, axis=1)))
    return out


def summary(result: SimResult) -> dict[str, Any]:
    """The metrics of :data:`METRICS`, the run's status and, when it is not ``completed``, the
    reason.

    The status is ``failed`` when the loop stopped the run early, ``diverged`` when it ran the
    whole horizon but :func:`divergence` finds it went unstable, else ``completed``. The second
    half is the ticks from ``N // 2`` on. ``energy_j`` integrates the applied voltage (held over
    each period) times the current, trapezoidal in the current within each period.
    """
    n_ticks = len(result)
    T = result.record_period
    out: dict[str, Any] = {"status": result.meta.get("status", "completed")}
    if "gains" in result.meta:
        out["gains"] = result.meta["gains"]
    if "check" in result.meta:
        out["check"] = result.meta["check"]
    planned = result.meta.get("ticks_planned")
    if n_ticks == 0:
        return out | {
            "steps": int(result.meta.get("ticks", 0)), "ticks_planned": planned,
            "wall_time_s": float(result.meta.get("wall_time_s", 0.0)),
        }  # fmt: skip
    err = error_norm(result)
    half = err[n_ticks // 2 :]
    v_cmd = result["v_cmd"]
    v_max = np.asarray(result.meta["v_max"], dtype=float)
    current = result["I"]
    n = current.shape[1]
    i_next = np.vstack([current[1:], result.final_state[2 * n : 3 * n][None, :]])
    late = result.t >= 0.1
    out.update(
        {
            "tracking_rms_m": _rms(err),
            "tracking_rms_last_half_m": _rms(half),
            "tracking_max_last_half_m": _max(half),
            "voltage_max_abs_v": float(np.max(np.abs(v_cmd))),
            "voltage_max_abs_after_100ms_v": (
                float(np.max(np.abs(v_cmd[late]))) if late.any() else float("nan")
            ),
            "voltage_ratio_max_after_100ms": (
                float(np.max(np.abs(v_cmd[late]) / v_max)) if late.any() else None
            ),
            "saturation_fraction": float(np.mean(np.any(np.abs(v_cmd) >= v_max, axis=1))),
            "energy_j": float(np.sum(result["v"] * 0.5 * (current + i_next)) * T),
            "steps": int(result.meta.get("ticks", n_ticks)),
            "ticks_planned": planned,
            "wall_time_s": float(result.meta.get("wall_time_s", 0.0)),
        }
    )
    if "e_measured" in result:
        measured = error_norm(result, measured=True)[n_ticks // 2 :]
        out["measured_tracking_rms_last_half_m"] = _rms(measured)
        out["measured_tracking_max_last_half_m"] = _max(measured)
    orientation = orientation_error_norm(result)
    if orientation is not None:
        late_o = orientation[n_ticks // 2 :]
        out["orientation_rms_last_half_rad"] = _rms(late_o)
        out["orientation_max_last_half_rad"] = _max(late_o)
    if "sigma_min" in result:
        out["sigma_min_min"] = float(np.min(result["sigma_min"]))
    out.update(drive_metrics(result, i_next))
    if out["status"] == "completed":
        reason = divergence(result, out)
        if reason is not None:
            out["status"] = "diverged"
            out["reason"] = reason
    return out


def format_table(metrics: dict[str, Any]) -> str:
    """A plain-text table of the metrics, one per line, with units."""
    rows = []
    for key, (desc, unit) in METRICS.items():
        if key not in metrics:
            continue
        value = metrics[key]
        if value is None:
            shown = "-"
        elif isinstance(value, bool):
            shown = "yes" if value else "no"
        else:
            shown = f"{value:d}" if isinstance(value, int) else f"{value:.4g}"
        rows.append(f"  {key:<34}{shown:>12}  {unit:<3} {desc}")
    width = max((len(r) for r in rows), default=40)
    line = "-" * width
    return "\n".join([line, *rows, line])
