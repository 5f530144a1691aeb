"""The rule of ``gains: auto`` applied to the paper's controller's parameters
(:meth:`voltarm.control.FuzzyTaskSpaceParams.resolve` calls it): what the configuration sets
is kept, the rest is chosen by rules 1 to 6 (:mod:`voltarm.control.design.bandwidth`) and the
premise sets by rules 7 and 8 (:mod:`voltarm.control.design.premise_sets`); with manual gains
only ``voltage_scale: model`` is resolved, at the initial configuration."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from voltarm.analysis.loop_model import LoopGains
from voltarm.control.base import ControllerSetting
from voltarm.control.design.bandwidth import AutoGains, auto_gains
from voltarm.control.design.premise_sets import PAPER_SETS, premise_widths, widen_for_projection
from voltarm.control.design.voltage_scale import model_voltage_scale, voltage_scale_matrix

_INPUTS = ("e", "ed", "edd")


def _fixed(params: Any) -> dict[str, Any]:
    """The values the configuration sets, which the rule keeps."""
    fixed: dict[str, Any] = {
        key: getattr(params, key) for key in ("kp", "kd", "alpha") if key in params.model_fields_set
    }
    if "voltage_scale" in params.model_fields_set and params.voltage_scale != "model":
        fixed["voltage_scale"] = params.voltage_scale
    ns = params.null_space
    if "null_space" in params.model_fields_set:
        if "gain" in ns.model_fields_set:
            fixed["k_null"] = ns.gain
        if "damping" in ns.model_fields_set:
            fixed["d_null"] = ns.damping
    return fixed


def _premise_sets(
    params: Any, chosen: AutoGains, setting: ControllerSetting
) -> tuple[dict[str, Any], AutoGains]:
    """Rules 7 and 8: the membership sets, and the choice with the sets said in its rule."""
    widths = premise_widths(setting.path_scale) if setting.path_scale is not None else PAPER_SETS
    gains = LoopGains(
        chosen.kp, chosen.kd, chosen.alpha, float(params.jacobian_scale),
        np.array(chosen.voltage_scale), params.inverse == "exact", float(params.damping),
        chosen.k_null, chosen.d_null, setting.delay, params.premise == "joint",
    )  # fmt: skip
    qs = [setting.q0, *list(setting.configurations)[3::4]]
    widths, factors = widen_for_projection(setting.robot, setting.motors, setting.task,
                                           setting.sampling_period, qs, gains, widths)  # fmt: skip
    sets = {name: {"center": w, "width": w} for name, w in zip(_INPUTS, widths, strict=True)}
    said = ", ".join(f"{name} {w:.3g}" for name, w in zip(_INPUTS, widths, strict=True))
    wider = [f"{name} x {k:.3g}" for name, k in zip(_INPUTS, factors, strict=True) if k > 1.0]
    why = f"; widened ({', '.join(wider)}, rule 8)" if wider else ""
    chosen = replace(chosen, rule=chosen.rule + f"; premise sets {said} (rule 7{why})",
                     membership=widths)  # fmt: skip
    return {"membership": type(params.membership).model_validate(sets)}, chosen


def resolve_gains(params: Any, setting: ControllerSetting) -> tuple[Any, AutoGains | None]:
    """The paper's controller's parameters with ``gains: auto`` and ``voltage_scale: model``
    resolved to numbers at the initial configuration.

    Args:
        params: :class:`~voltarm.control.fuzzy_task_space.FuzzyTaskSpaceParams` with
            ``premise`` and ``inverse`` resolved
            (:meth:`~voltarm.control.fuzzy_task_space.FuzzyTaskSpaceParams.resolved_for`).
        setting: The run: nominal model, task, sampling period, ``q0``, the configurations
            along the path (rule 6), the path's size, speed and acceleration (rule 7) and the
            sensor's delay.

    Returns:
        The resolved parameters and, with ``gains: auto``, what was chosen.
    """
    robot, motors, q0 = setting.robot, setting.motors, setting.q0
    if params.gains != "auto":
        if params.voltage_scale == "model":
            scale = model_voltage_scale(robot, motors, q0)
            return params.model_copy(update={"voltage_scale": scale.tolist()}), None
        voltage_scale_matrix(params.voltage_scale, robot, motors, q0)  # checked before the run
        return params, None
    ns = params.null_space
    chosen = auto_gains(
        robot, motors, setting.task, setting.sampling_period, q0,
        jacobian_scale=float(params.jacobian_scale), exact=params.inverse == "exact",
        damping=float(params.damping), fixed=_fixed(params),
        configurations=setting.configurations, delay=setting.delay,
    )  # fmt: skip
    null = ns.model_copy(update={"gain": chosen.k_null, "damping": chosen.d_null})
    update: dict[str, Any] = {
        "kp": chosen.kp, "kd": chosen.kd, "alpha": chosen.alpha,
        "voltage_scale": [list(row) for row in chosen.voltage_scale], "null_space": null,
    }  # fmt: skip
    if "membership" not in params.model_fields_set:
        sets, chosen = _premise_sets(params, chosen, setting)
        update.update(sets)
    return params.model_copy(update=update), chosen
