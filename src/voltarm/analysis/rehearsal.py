"""The rehearsal: the first moments of the run on the controller's own nominal model.

The linearised loop holds the consequents equal; in a run they spread within the first tens of
milliseconds (the start's transient), and from then on the estimator's output depends on its
premise: a learned feedback (:mod:`voltarm.analysis.loop_model`). What the consequents learn,
whether the start saturates the amplifier and winds the estimator up, and whether the first
voltage is within ``v_max``, depend on the gains, the sets, the start and the path, and are not
linear. The rehearsal runs the closed loop over the first :data:`HORIZON` seconds on the
nominal plant (the controller's robot and motors: none of ``uncertainty``'s payload, friction
or motor errors, and of the sensor only its delay), with the run's controller, path,
disturbances, amplifier and integrator, and keeps what the check needs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.errors import SimulationError

FloatArray = np.ndarray

#: Simulated seconds of the rehearsal (or the run's duration, if shorter).
HORIZON = 1.0


@dataclass(frozen=True)
class Rehearsal:
    """What the nominal loop did over the rehearsal.

    Attributes:
        horizon: Seconds rehearsed [s]. stopped: Why the nominal loop stopped early (None: it
            ran the horizon).
        first_voltage: The commanded voltage of the first tick [V], (n,).
        v_max: The amplifier limits [V], (n,).
        saturation: Share of the ticks after ``settle`` with a motor at its limit.
        settle: The settle time it was counted from [s].
        consequents_mid, consequents_end: ``ybar`` at the horizon's half and end [V],
            (n, rules); None without a fuzzy estimator.
        q_end: The configuration at the end.
        f_peak: The largest ``|f| / v_max`` of any motor (wind-up of the estimator).
        error_end: The task error norm at the end [m].
        ticks: Ticks rehearsed.
    """

    horizon: float
    stopped: str | None
    first_voltage: FloatArray
    v_max: FloatArray
    saturation: float
    settle: float
    consequents_mid: FloatArray | None
    consequents_end: FloatArray | None
    q_end: FloatArray
    f_peak: float
    error_end: float
    ticks: int

    @property
    def first_ratio(self) -> float:
        """The first tick's largest ``|v| / v_max``."""
        return float(np.max(np.abs(self.first_voltage) / self.v_max))


def rehearse(
    plant: Any,
    controller: Any,
    trajectory: Any,
    disturbances: Sequence[Any],
    x0: FloatArray,
    sampling_period: float,
    substeps: int,
    duration: float,
    delay: int = 0,
    settle: float = 0.1,
    horizon: float = HORIZON,
) -> Rehearsal:
    """Run the nominal loop for the first ``horizon`` seconds (joint limits not checked: the
    path check and the posture check see them) and summarise it.

    Args:
        plant: The nominal plant (the controller's robot and motors).
        controller: The run's controller (reset before and, by the run, after).
        trajectory, disturbances, x0, sampling_period, substeps: As the run has them.
        duration: The run's duration [s] (the rehearsal is no longer).
        delay: The sensor's delay [ticks] (its noise and quantisation are left out).
        settle: Saturation is counted after this time [s] (``monitor.settle_time``).
    """
    from voltarm.sim import compute_ticks, simulate
    from voltarm.uncertainty import Sensor

    T = float(sampling_period)
    ticks = max(1, min(compute_ticks(duration, T), round(horizon / T)))
    sensor = Sensor(plant.n, delay_ticks=delay) if delay else None
    stopped = None
    try:
        result = simulate(plant, controller, trajectory, disturbances, duration=ticks * T,
                          sampling_period=T, substeps=substeps, x0=x0, sensor=sensor,
                          check_joint_limits=False)  # fmt: skip
    except SimulationError as exc:
        if exc.result is None:
            raise
        result, stopped = exc.result, str(exc)
    v_max = np.asarray(result.meta["v_max"], dtype=float)
    v_cmd = result["v_cmd"]
    late = result.t >= settle
    saturation = float(np.mean(np.any(np.abs(v_cmd[late]) >= v_max, axis=1))) if late.any() else 0.0
    ybar = result.signals.get("ybar")
    k = len(result) - 1
    f_peak = float(np.max(np.abs(result["f"]) / v_max)) if "f" in result else 0.0
    err = float(np.linalg.norm(result["e"][k][:3])) if "e" in result and k >= 0 else float("nan")
    return Rehearsal(
        horizon=ticks * T, stopped=stopped, first_voltage=np.array(v_cmd[0]), v_max=v_max,
        saturation=saturation, settle=settle,
        consequents_mid=None if ybar is None else np.array(ybar[k // 2]),
        consequents_end=None if ybar is None else np.array(ybar[k]),
        q_end=np.array(result["q"][k]), f_peak=f_peak, error_end=err, ticks=len(result),
    )  # fmt: skip
