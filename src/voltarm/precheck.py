"""The check before a run, for an :class:`~voltarm.experiment.Experiment`: what it hands to
:func:`voltarm.analysis.assess.assess` (the configurations along the path, the sensor, the
rehearsal on the nominal model, the integrator's choice) and what the experiment has that the
check does not model.

Each function takes the experiment (an :class:`~voltarm.experiment.Experiment`) and only reads
it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from voltarm.analysis.assess import CheckInputs, SensorModel, assess
from voltarm.analysis.law_loop import LawModel
from voltarm.analysis.loop_model import LoopGains
from voltarm.analysis.rehearsal import rehearse
from voltarm.analysis.report import StabilityReport
from voltarm.control.fuzzy_task_space import FuzzyTaskSpaceController
from voltarm.plants import electric_arm
from voltarm.robot.reach import path_indices
from voltarm.sim.step_size import choose_step

FloatArray = np.ndarray


def check(exp: Any) -> StabilityReport | None:
    """The check before the run (``voltarm check``, :mod:`voltarm.analysis.assess`): the
    linearised loop at the start and along the path with the sensor's delay, a rehearsal of
    the first second on the nominal model, the premise the paper's estimator learns there,
    noise, the null space, the integrator. A baseline brings its own linear law (its
    controller's ``loop_law``); None for a controller with neither."""
    fuzzy = isinstance(exp.controller, FuzzyTaskSpaceController)
    if not fuzzy and not hasattr(exp.controller, "loop_law"):
        return None
    cfg = exp.loaded.config
    T = cfg.sampling_period
    q0 = exp.x0[: exp.robot.nq]
    qs: list[FloatArray] = [q0]
    times: list[float | None] = [None]
    if exp.path_check is not None:
        for i in path_indices(exp.path_check):
            qs.append(exp.path_check.q[i])
            times.append(float(exp.path_check.times[i]))
    s = cfg.uncertainty.sensor
    law = None if fuzzy else exp.controller.loop_law(s.delay_ticks)
    gains = LoopGains.of(exp.controller, delay=s.delay_ticks) if fuzzy else None
    nominal = electric_arm(exp.robot, exp.motors, backend=cfg.integration.backend)
    tau_e = np.asarray(exp.motors.L) / np.asarray(exp.motors.R)
    nominal_step = choose_step(nominal, exp.x0, T, None, exp.robot.joint_names, tau_e)
    rehearsal = rehearse(
        nominal, exp.controller, exp.trajectory, exp.disturbances, exp.x0, T,
        max(exp.substeps, nominal_step.substeps), cfg.duration, s.delay_ticks,
        cfg.monitor.settle_time,
    )  # fmt: skip
    ns = getattr(exp.controller.params, "null_space", None)
    posture = None if ns is None or ns.posture is None else np.asarray(ns.posture, dtype=float)
    inputs = CheckInputs(
        robot=exp.robot, motors=exp.motors, task=exp.task, T=T, gains=gains,
        configurations=qs, times=times, auto=exp.auto is not None,
        sensor=SensorModel(s.noise_q, s.noise_qd, s.quantization, s.delay_ticks),
        duration=cfg.duration, rehearsal=rehearsal,
        rule_bits=exp.controller.estimator.rule_bits if fuzzy else np.zeros((0, 3)),
        tau_e=tau_e, trajectory=exp.trajectory, posture=posture,
        check_limits=cfg.monitor.joint_limits,
        null_space_motion=exp.null_space_motion,
        integrator=None if exp.step is None else (exp.step.describe(), exp.step.as_dict()),
        not_modelled=not_modelled(exp, rehearsal.horizon, law),
        saturation_max=cfg.monitor.saturation_max, law=law,
    )  # fmt: skip
    return assess(inputs)


def not_modelled(exp: Any, horizon: float, law: LawModel | None = None) -> tuple[str, ...]:
    """What this experiment has that the check does not model (``law``: a baseline's)."""
    cfg = exp.loaded.config
    unc = cfg.uncertainty
    out = [
        "the motion's Coriolis and back-EMF terms (the loop is linearised at rest at each "
        "configuration)",
        f"saturation and the estimator's learning after the first {horizon:g} s (beyond the "
        "drift a noisy sensor drives)"
        if law is None
        else f"saturation after the first {horizon:g} s",
        *(() if law is None else law.not_modelled),
    ]
    if law is not None and exp.task.m < exp.robot.nv and law.ideal is not None:
        out.append("the null-space motion beyond the law's ideal closed loop (the current in "
                   "steady state, the nominal model)")  # fmt: skip
    plant = []
    if unc.payload_mass > 0:
        plant.append(f"a payload of {unc.payload_mass:g} kg")
    if unc.link_mass_scale != 1.0:
        plant.append(f"link masses x {unc.link_mass_scale:g}")
    if unc.motor_scale:
        plant.append("motor parameters " + ", ".join(
            f"{k} x {v:g}" for k, v in unc.motor_scale.items()))  # fmt: skip
    if np.any(np.asarray(unc.viscous_friction if not isinstance(unc.viscous_friction, dict)
                         else list(unc.viscous_friction.values()), dtype=float)):  # fmt: skip
        plant.append("viscous friction")
    if np.any(np.asarray(unc.coulomb_friction if not isinstance(unc.coulomb_friction, dict)
                         else list(unc.coulomb_friction.values()), dtype=float)):  # fmt: skip
        plant.append("Coulomb friction")
    if plant:
        out.append("the plant's uncertainty (" + ", ".join(plant) + "): the check uses the "
                   "controller's nominal model")  # fmt: skip
    motors = exp.arm.motors
    if motors.thermal is not None:
        out.append("the windings' heating (the check takes the resistance R, at reftemp)")
    if motors.limits is not None:
        out.append("the drive's torque, current and current-rate limits")
    if motors.cogging is not None:
        out.append("the cogging torque")
    if motors.lugre is not None:
        out.append("LuGre friction (its bristles' spring, damping and Stribeck curve)")
    s = unc.sensor
    if s.quantization > 0:
        out.append("quantisation as the deterministic error it is (taken as white noise of "
                   "Q/sqrt(12))")  # fmt: skip
    if s.noise_q > 0 or s.noise_qd > 0:
        out.append("noise beyond its linear steady-state effect and drift")
    if exp.disturbances:
        out.append(f"the disturbance voltages after the first {horizon:g} s")
    if cfg.monitor.check_path:
        out.append(f"joint limits and singularities between the {cfg.monitor.path_samples} "
                   "instants of the path check")  # fmt: skip
    else:
        out.append("joint limits and singularities along the path (monitor.check_path: off)")
    return tuple(out)
