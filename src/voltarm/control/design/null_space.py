"""The null-space posture of a redundant arm under ``gains: auto`` (rule 5 of docs/gains.md).

The posture term ``Sigma P (k_null (q_p - q) - d_null qd)`` holds the self-motion of a redundant
arm against what the estimator cannot cancel there (gravity, back-EMF and coupling outside the
range of ``Sigma Jh^+``). The rule's gains, ``k_null = (kd/5)^2``, ``d_null = 2 kd/5``, scale with
the bandwidth: when a sensor's delay lowers kd, the posture softens with its square and gravity
pulls the self-motion further. The ideal closed loop along the whole path
(:func:`voltarm.analysis.posture.ideal_motion`) shows where the joints go; while a joint comes
closer to a limit than twice :data:`~voltarm.analysis.posture.LIMIT_MARGIN` of its range, the
posture is stiffened (``k_null`` by 4, ``d_null`` by 2: critically damped still), as long as the
linearised loop still decays.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from voltarm.analysis.loop_model import LoopGains
from voltarm.analysis.posture import LIMIT_MARGIN, PostureCheck, ideal_motion
from voltarm.control.base import ControllerSetting
from voltarm.control.design.bandwidth import AutoGains

FloatArray = np.ndarray

#: How many times the posture may be stiffened.
STIFFEN_STEPS = 3


def keep_null_space_inside(
    params: Any, auto: AutoGains, setting: ControllerSetting, fixed: bool = False
) -> tuple[Any, AutoGains, PostureCheck]:
    """Stiffen the rule's null-space posture until the ideal closed loop keeps every joint at
    least ``2 LIMIT_MARGIN`` of its range from its limits (or the loop would no longer decay).

    Args:
        params: The resolved parameters (``gains: auto``). auto: What the rule chose.
        setting: The run (the nominal model, the path, its duration, the sensor's delay).
        fixed: The configuration sets the null-space gain or damping: they are kept.

    Returns:
        The parameters, the choice (its rule says what was changed), and the ideal closed
        loop's joint motion with them (its ``margin``: the closest approach to a limit, as a
        share of that joint's range).
    """
    from voltarm.analysis.stability import check_at

    robot, motors, task, q0 = setting.robot, setting.motors, setting.task, setting.q0
    trajectory, duration, T = setting.trajectory, setting.duration, setting.sampling_period
    ns = params.null_space
    gains = LoopGains.of_params(params, robot.nv, task.m, setting.delay)
    posture = None if ns.posture is None else np.asarray(ns.posture, dtype=float)
    motion = ideal_motion(robot, motors, task, trajectory, gains, q0, duration, posture)
    steps = 0
    while not fixed and motion.margin < 2.0 * LIMIT_MARGIN and steps < STIFFEN_STEPS:
        trial = gains.replace(k_null=4.0 * gains.k_null, d_null=2.0 * gains.d_null)
        check = check_at(robot, motors, task, T, q0, trial)
        if max(check.rho_frozen, check.rho) >= 1.0:
            break
        new = ideal_motion(robot, motors, task, trajectory, trial, q0, duration, posture)
        if new.margin <= motion.margin:
            break
        gains, motion, steps = trial, new, steps + 1
    if steps:
        null = ns.model_copy(update={"gain": gains.k_null, "damping": gains.d_null})
        params = params.model_copy(update={"null_space": null})
        auto = replace(
            auto, k_null=gains.k_null, d_null=gains.d_null,
            rule=auto.rule + f"; null-space posture stiffened {4**steps:g} times (k_null "
            f"{gains.k_null:.4g}, d_null {gains.d_null:.4g}) to keep the joints "
            f"{100 * motion.margin:.1f} % of their range from the limits (rule 5)",
        )  # fmt: skip
    return params, auto, motion
