"""The estimator's premise sets under ``gains: auto`` (rules 7 and 8 of docs/gains.md).

Rule 7: the paper's sets (e 0.1, ed 0.5, edd 5, center = width) widened in proportion to the
path where it is larger, faster or accelerates harder than the paper's circle; never narrowed.

Rule 8: the feedback an estimator can learn through its premise is its consequents' spread over
the set's width (:mod:`voltarm.analysis.premise`); with ``anti_windup`` the projection keeps every
consequent within ``±v_max``, so no spread exceeds ``2 v_max``. Each set is widened until the
loop with consequents spread that far along its input still decays with a margin of
:data:`~voltarm.analysis.premise.PREMISE_MARGIN`: a feedback the estimator cannot learn cannot
destabilise the loop. Widening costs nothing measurable in tracking (the paper's sets and sets
30 times wider tracked the UR5, the Panda and the SCARA to the same 0.01 um): the estimator's
work is its adaptation, not its premise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.analysis.loop_model import LoopGains, LoopModel, linearise_plant, stability_scale
from voltarm.analysis.premise import PREMISE_MARGIN, spread_premise
from voltarm.robot import Robot, Task

FloatArray = np.ndarray

#: The paper's premise sets (c = sigma) for its circle: e [m], ed [m/s], edd [m/s^2].
PAPER_SETS = (0.1, 0.5, 5.0)
#: The paper's circle (radius 0.1 m, 6 s a lap): bounding-box diagonal [m], speed [m/s],
#: acceleration [m/s^2].
PAPER_PATH = (0.2 * 2**0.5, 0.1 * 3.141592653589793 / 3, 0.1 * (3.141592653589793 / 3) ** 2)


def premise_widths(path_scale: tuple[float, float, float]) -> tuple[float, float, float]:
    """Rule 7: the paper's premise sets, widened in proportion to the path's size, speed and
    acceleration where they exceed the paper's circle's, never narrowed.

    Args:
        path_scale: The path's bounding-box diagonal [m], largest speed [m/s] and largest
            acceleration [m/s^2].
    """
    return tuple(
        float(base * max(1.0, value / ref))
        for base, value, ref in zip(PAPER_SETS, path_scale, PAPER_PATH, strict=True)
    )  # type: ignore[return-value]


def projection_margins(
    robot: Robot,
    motors: MotorBank,
    task: Task,
    sampling_period: float,
    configurations: Sequence[FloatArray],
    gains: LoopGains,
) -> tuple[float, float, float]:
    """For each input (e, ed, edd), the factor by which consequents spread by ``2 v_max`` along
    it alone may grow before the linearised loop does (the smallest over the configurations;
    below 1: a spread the projection allows destabilises it)."""
    spread = 2.0 * np.asarray(motors.v_max, dtype=float)
    out = [float("inf")] * 3
    for q in configurations:
        _, _, Ad, Bd = linearise_plant(robot, motors, np.asarray(q, dtype=float), sampling_period)
        _, _, Jt = task.kinematics(np.asarray(q, dtype=float))
        model = LoopModel(Ad, Bd, np.array(Jt), sampling_period, gains, 1.0 / 8.0)
        for j in range(3):
            spread_model = replace(model, premise=spread_premise(model, spread, j), _cache={})
            out[j] = min(out[j], stability_scale(spread_model))
    return out[0], out[1], out[2]


def widen_for_projection(
    robot: Robot,
    motors: MotorBank,
    task: Task,
    sampling_period: float,
    configurations: Sequence[FloatArray],
    gains: LoopGains,
    widths: Sequence[float],
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Rule 8: the sets (center = width) widened so that :func:`projection_margins` is at
    least :data:`PREMISE_MARGIN` for each input.

    The learned feedback is ``spread * c / sigma^2``: with c = sigma, widening a set k times
    divides it by k and multiplies the margin by k, so one evaluation per input suffices.

    Returns:
        The widths (e, ed, edd) and the factor each was widened by (1: kept).
    """
    base = tuple(float(w) for w in widths)
    probe = gains.replace(centers=base, widths=base)
    margins = projection_margins(robot, motors, task, sampling_period, configurations, probe)
    factors = tuple(
        max(1.0, PREMISE_MARGIN / m) if 0.0 < m < float("inf") else 1.0 for m in margins
    )
    new = tuple(w * k for w, k in zip(base, factors, strict=True))
    return (new[0], new[1], new[2]), (factors[0], factors[1], factors[2])
