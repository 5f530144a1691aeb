"""The check before a run (``voltarm check``, and ``voltarm run`` first): every part, one verdict.

The parts, each a model of something a run has:

- **the linearised loop** at the start and along the path, with the sensor's delay
  (:mod:`voltarm.analysis.stability`, :mod:`voltarm.analysis.loop_model`);
- **the rehearsal**: the first second on the nominal model, for the first tick's voltage, the
  start's saturation and wind-up, and the consequents the estimator learns
  (:mod:`voltarm.analysis.rehearsal`);
- **the learned premise**: the loop linearised again with the feedback those consequents give
  through the membership functions, its margin, and, with a noisy sensor, its drift over the
  run (:mod:`voltarm.analysis.premise`);
- **noise**: the voltage jitter the sensor's noise and quantisation cause in the loop;
- **the null space** of a redundant arm: the ideal closed loop's joint motion against the limits
  (:mod:`voltarm.analysis.posture`);
- **the integrator**: the RK4 step against the plant's fastest mode
  (:mod:`voltarm.sim.step_size`).

The report (:class:`~voltarm.analysis.report.StabilityReport`) is in :mod:`voltarm.analysis.report`.

A baseline (no estimator) brings its own linear law (:class:`~voltarm.analysis.law_loop.LawModel`,
:mod:`voltarm.analysis.law_loop`) for the loop and its ideal closed loop for the null space;
the rehearsal is the same, the premise's parts do not apply.

Each gives findings of a level; the verdict is the worst: ``unstable`` (exit 3 of ``voltarm
check``), ``at risk``, ``marginal``, ``stable``. Every report ends with what it does not model
for this configuration (:attr:`StabilityReport.not_modelled`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.analysis.law_loop import LawModel, check_law_at, saturated_radius
from voltarm.analysis.loop_model import LoopGains, LoopModel, linearise_plant
from voltarm.analysis.premise import (
    PREMISE_MARGIN,
    noise_effects,
    sensitivity,
    spread_premise,
    time_to_growth,
)
from voltarm.analysis.rehearsal import Rehearsal
from voltarm.analysis.report import LEVELS, Finding, StabilityReport
from voltarm.analysis.stability import MARGINAL, LoopCheck, check_at, configuration_findings
from voltarm.robot import Robot, Task

FloatArray = np.ndarray

#: Three standard deviations of the noise's voltage jitter beyond this share of ``v_max``:
#: ``at risk``.
JITTER_MAX = 0.5


@dataclass(frozen=True)
class SensorModel:
    """The sensor as the check sees it: white noise (std) on q and qd, an encoder step, a delay
    [ticks]."""

    noise_q: float = 0.0
    noise_qd: float = 0.0
    quantization: float = 0.0
    delay: int = 0

    @property
    def noisy(self) -> bool:
        """Whether it adds noise or quantisation."""
        return self.noise_q > 0 or self.noise_qd > 0 or self.quantization > 0

    @property
    def q_std(self) -> float:
        """The white noise on q that stands for noise and quantisation (``Q / sqrt(12)``)."""
        return float(np.hypot(self.noise_q, self.quantization / np.sqrt(12.0)))


@dataclass(frozen=True)
class CheckInputs:
    """What the check needs of an experiment (built by
    :meth:`voltarm.experiment.Experiment.check`).

    Attributes:
        robot, motors: The controller's nominal model. task: The tracked coordinates.
        T: Sampling period [s]. gains: The paper's law's numbers (with the sensor's delay);
            None for a baseline, whose law is ``law``.
        configurations, times: Where to linearise (the start first, time None).
        auto: The gains come from ``gains: auto``.
        sensor: The sensor. duration: The run's duration [s].
        rehearsal: The nominal rehearsal (None: not run).
        rule_bits: The estimator's rule table, (rules, 3).
        tau_e: The motors' ``L/R`` [s].
        trajectory: The desired path (for the null-space check; None: skipped).
        posture: The null-space posture (None: q0). check_limits: Whether joint limits count.
        null_space_motion: The ideal loop's joint motion when the build already integrated it
            with these gains (:class:`voltarm.analysis.posture.PostureCheck`; None: here).
        integrator: ``voltarm.sim.step_size.StepChoice.describe()`` and its ``as_dict()``.
        not_modelled: What the configuration has that no part models (from the experiment).
        saturation_max: ``monitor.saturation_max``.
        law: A baseline's law as the check models it (None: the paper's controller).
    """

    robot: Robot
    motors: MotorBank
    task: Task
    T: float
    gains: LoopGains | None
    configurations: Sequence[FloatArray]
    times: Sequence[float | None]
    auto: bool
    sensor: SensorModel
    duration: float
    rehearsal: Rehearsal | None
    rule_bits: FloatArray
    tau_e: FloatArray
    trajectory: Any = None
    posture: FloatArray | None = None
    check_limits: bool = True
    null_space_motion: Any = None
    integrator: tuple[str, dict[str, Any]] | None = None
    not_modelled: tuple[str, ...] = ()
    saturation_max: float = 0.2
    law: LawModel | None = None

    @property
    def delay(self) -> int:
        """The sensor's delay [ticks]."""
        return self.law.delay if self.law is not None else self._gains.delay

    @property
    def _gains(self) -> LoopGains:
        """The paper's law's numbers (refused for a baseline)."""
        if self.gains is None:
            raise TypeError("CheckInputs.gains: a baseline's check has no estimator's gains")
        return self.gains


def _phase_note(inp: CheckInputs, figures: dict[str, Any]) -> str:
    """The phase the unmodelled delays cost at the velocity loop's crossover kd."""
    kd = inp.law.crossover if inp.law is not None else inp._gains.kd
    d, T = inp.delay, inp.T
    tau = float(np.max(inp.tau_e))
    hold, delay = kd * T / 2.0, kd * d * T
    total = kd * (T / 2.0 + tau + d * T)
    figures["phase_lag_rad"] = {"hold": hold, "armature": kd * tau, "sensor_delay": delay,
                                "total": total}  # fmt: skip
    text = (
        f"phase at the crossover kd = {kd:.4g} 1/s: {hold:.3g} rad of zero-order hold, "
        f"{kd * tau:.3g} rad of armature lag (L/R = {1e3 * tau:.3g} ms)"
    )
    if d:
        text += f", {delay:.3g} rad ({np.degrees(delay):.0f} deg) of the sensor's {d}-tick delay"
    return text + f"; {total:.3g} rad in all"


def _rehearsal_findings(inp: CheckInputs, reh: Rehearsal) -> list[Finding]:
    out: list[Finding] = []
    names = inp.robot.joint_names
    if reh.stopped:
        out.append(Finding("unstable", "rehearsal", (
            f"on the nominal model the loop stops within the first {reh.horizon:g} s: "
            f"{reh.stopped}"
        )))  # fmt: skip
    ratio = np.abs(reh.first_voltage) / reh.v_max
    i = int(np.argmax(ratio))
    if ratio[i] > 1.0:
        out.append(Finding("at risk", "start", (
            f"the first tick commands {reh.first_voltage[i]:.4g} V on joint {names[i]!r}, "
            f"{ratio[i]:.3g} times its v_max = {reh.v_max[i]:g} V (the start's error and the "
            "gains): the run starts in saturation; start on the path, or lower kp and kd"
        )))  # fmt: skip
    if reh.saturation > inp.saturation_max:
        out.append(Finding("unstable", "saturation", (
            f"on the nominal model a motor sits at its voltage limit in "
            f"{100 * reh.saturation:.0f} % of the ticks from t = {reh.settle:g} s to "
            f"{reh.horizon:g} s (monitor.saturation_max = {100 * inp.saturation_max:g} %): the "
            "loop chatters or winds up; lower the gains or the start's error"
        )))  # fmt: skip
    elif reh.saturation > 0.02:
        out.append(Finding("at risk", "saturation", (
            f"on the nominal model a motor sits at its voltage limit in "
            f"{100 * reh.saturation:.1f} % of the ticks from t = {reh.settle:g} s to "
            f"{reh.horizon:g} s"
        )))  # fmt: skip
    if reh.f_peak > 1.0:
        out.append(Finding("at risk", "wind-up", (
            f"the estimator's output reached {reh.f_peak:.3g} times v_max within the first "
            f"{reh.horizon:g} s: it winds up (controller.anti_windup: true stops it)"
        )))  # fmt: skip
    return out


def _premise_part(
    inp: CheckInputs, reh: Rehearsal, figures: dict[str, Any], notes: list[str]
) -> list[Finding]:
    """The loop with the learned premise feedback: its margin, and when drift closes it."""
    out: list[Finding] = []
    if reh.consequents_end is None or inp.gains is None:
        return out
    g, T = inp.gains, inp.T
    c, w = np.array(g.centers), np.array(g.widths)
    G_end, _ = sensitivity(c, w, inp.rule_bits, reh.consequents_end)
    _, _, Ad, Bd = linearise_plant(inp.robot, inp.motors, reh.q_end, T)
    _, _, Jt = inp.task.kinematics(reh.q_end)
    model = LoopModel(Ad, Bd, np.array(Jt), T, g, 1.0 / 8.0, G_end)
    from voltarm.analysis.loop_model import stability_scale

    scale = stability_scale(model)
    figures["premise_margin"] = scale
    notes.append(
        f"learned premise (the estimator after the first {reh.horizon:g} s on the nominal "
        f"model): its feedback may grow {scale:.3g} times before the loop does "
        f"(spectral radius with it {model.radius():.6f})"
    )
    sets = f"e {c[0]:.3g}, ed {c[1]:.3g}, edd {c[2]:.3g}"
    widen = "widen controller.membership (gains: auto widens the sets it chooses) or lower alpha"
    if scale < 1.0:
        out.append(Finding("unstable", "premise", (
            f"the feedback the estimator learns through its premise in the first "
            f"{reh.horizon:g} s makes the linearised loop grow (spectral radius "
            f"{model.radius():.4g}): its membership sets ({sets}) are narrow for the spread of "
            f"its consequents; {widen}"
        )))  # fmt: skip
        return out
    if scale < PREMISE_MARGIN:
        out.append(Finding("at risk", "premise", (
            f"the feedback the estimator learns through its premise leaves a margin of only "
            f"{scale:.3g} (the loop grows if it grows {scale:.3g} times; {PREMISE_MARGIN:g} is "
            f"wanted); {widen}"
        )))  # fmt: skip
    # drift under measurement noise (the rehearsal's own change of G is learning of a
    # time-varying uncertainty as much as drift, and is not extrapolated)
    if not inp.sensor.noisy:
        return out
    noisy = noise_effects(model, inp.sensor.q_std, inp.sensor.noise_qd)
    if noisy is None:
        return out
    jitter = noisy.voltage_std
    figures["noise_voltage_std_v"] = jitter
    share = 3.0 * jitter / reh.v_max
    k = int(np.argmax(share))
    notes.append(
        f"noise: the sensor's noise makes the voltage jitter by {jitter[k]:.3g} V (one "
        f"standard deviation) on joint {inp.robot.joint_names[k]!r}, and the learned "
        f"feedback drift by up to {np.max(np.abs(noisy.drift)) / T:.3g} per second"
    )
    if share[k] > JITTER_MAX:
        out.append(Finding("at risk", "noise", (
            f"the sensor's noise makes the voltage of joint "
            f"{inp.robot.joint_names[k]!r} jitter by {jitter[k]:.3g} V (one standard "
            f"deviation; three are {100 * share[k]:.0f} % of its v_max)"
        )))  # fmt: skip
    figures["premise_drift_per_s"] = float(np.max(np.abs(noisy.drift)) / T)
    when = time_to_growth(model, noisy.drift, reh.horizon, inp.duration)
    figures["premise_growth_time_s"] = when
    if when is not None:
        out.append(Finding("at risk", "drift", (
            f"the sensor's noise makes the estimator's learned premise feedback drift (the "
            f"parameter drift of adaptive control) and, at its rate, makes the loop grow at "
            f"t = {when:.3g} s of the {inp.duration:g} s run; {widen}"
        )))  # fmt: skip
    return out


def _projection_note(inp: CheckInputs, model: LoopModel) -> str:
    """How far the consequents could spread (2 v_max, the projection) before the loop grows."""
    from voltarm.analysis.loop_model import stability_scale

    spread = 2.0 * np.asarray(inp.motors.v_max, dtype=float)
    scales = [
        stability_scale(replace(model, premise=spread_premise(model, spread, j), _cache={}))
        for j in range(3)
    ]
    return ", ".join(f"{name} {s:.3g}" for name, s in zip(("e", "ed", "edd"), scales, strict=True))


def _posture_findings(inp: CheckInputs, figures: dict[str, Any], notes: list[str]) -> list[Finding]:
    from voltarm.analysis.posture import LIMIT_MARGIN, ideal_motion

    q0 = np.asarray(inp.configurations[0], dtype=float)
    res = inp.null_space_motion
    if res is None and inp.law is not None:
        if inp.law.ideal is None:
            return []
        res = ideal_motion(inp.robot, inp.motors, inp.task, inp.trajectory, inp.law.ideal, q0,
                           inp.duration, inp.posture, mode=inp.law.ideal_mode)  # fmt: skip
    elif res is None:
        res = ideal_motion(inp.robot, inp.motors, inp.task, inp.trajectory, inp._gains, q0,
                           inp.duration, inp.posture)  # fmt: skip
    figures["null_space_limit_margin"] = res.margin
    where = (
        f"joint {res.joint!r} comes to {res.value:.4g} at t = {res.time:.3g} s (limits "
        f"[{res.lower:.4g}, {res.upper:.4g}], {100 * res.margin:.1f} % of its range from the "
        "nearer)"
    )
    notes.append(f"null space (the ideal closed loop of the redundant arm over the run): {where}")
    if not inp.check_limits:
        return []
    if res.margin < 0.0:
        return [Finding("unstable", "posture", (
            f"the null-space motion of the ideal closed loop leaves the joint limits: {where}; "
            "give controller.null_space.posture or a larger gain, or another robot.initial"
        ))]  # fmt: skip
    if res.margin < LIMIT_MARGIN:
        return [Finding("at risk", "posture", (
            f"the null-space motion of the ideal closed loop comes close to a joint limit: "
            f"{where}"
        ))]  # fmt: skip
    return []


def _loop_checks(inp: CheckInputs) -> tuple[LoopCheck, ...]:
    """The linearised loop at each configuration (the paper's law's, or the baseline's)."""
    if inp.law is not None:
        law = inp.law
        return tuple(
            check_law_at(inp.robot, inp.motors, inp.task, inp.T, q, law, t)
            for q, t in zip(inp.configurations, inp.times, strict=True)
        )
    return tuple(
        check_at(inp.robot, inp.motors, inp.task, inp.T, q, inp._gains, t)
        for q, t in zip(inp.configurations, inp.times, strict=True)
    )


def _law_findings(
    inp: CheckInputs, law: LawModel, checks: Sequence[LoopCheck], findings: list[Finding]
) -> list[Finding]:
    """A baseline's own findings, and a growing loop of a saturating law told as what it is:
    when the loop with the saturating feedback saturated decays (or is marginal), the growth
    inside the boundary layer is a chatter between its limits, not a divergence."""
    out = [Finding(*f) for f in law.findings]
    grows = [f for f in findings if f.topic == "frozen"]
    if not grows or law.saturated is None:
        return findings + out
    worst = max(checks, key=lambda c: c.rho_frozen)
    held = max(saturated_radius(inp.robot, inp.motors, inp.task, inp.T, c.q, law) for c in checks)
    if not held <= 1.0 + MARGINAL:
        return findings + out
    chatter = Finding("at risk", "chatter", (
        f"inside its boundary layer the linearised loop grows {worst.where} (spectral radius "
        f"{worst.rho_frozen:.6f} > 1), but with the switching term saturated it does not "
        f"(spectral radius {held:.6f}): the loop chatters between the bound's limits instead of "
        "diverging; a wider boundary layer (a larger phi, or a smaller bound K) or "
        "controller.gains: auto removes the chatter"
    ))  # fmt: skip
    return [f for f in findings if f.topic != "frozen"] + [chatter] + out


def _stable_reason(inp: CheckInputs, checks: Sequence[LoopCheck]) -> str:
    """Why the verdict is ``stable``."""
    worst = max(checks, key=lambda c: c.rho_frozen)
    if inp.law is not None:
        return (
            f"every configuration checked decays (largest spectral radius "
            f"{worst.rho_frozen:.6f})"
            + (", and the rehearsal on the nominal model neither stops nor saturates"
               if inp.rehearsal is not None else "")
        )  # fmt: skip
    adaptive = max(checks, key=lambda c: c.rho)
    return (
        f"every configuration checked decays, with the estimator frozen (largest spectral "
        f"radius {worst.rho_frozen:.6f}) and with its adaptation linearised "
        f"({adaptive.rho:.6f})"
        + (
            ", and so does the loop with what it learns in the rehearsal"
            if inp.rehearsal is not None
            else ""
        )
    )


def assess(inp: CheckInputs) -> StabilityReport:
    """The check (see the module docstring)."""
    checks = _loop_checks(inp)
    gains = inp.gains if inp.law is None else None
    findings = [Finding(*f) for f in configuration_findings(inp.robot, checks, gains, inp.auto,
                                                              inp.delay)]  # fmt: skip
    if inp.law is not None:
        findings = _law_findings(inp, inp.law, checks, findings)
    notes: list[str] = []
    figures: dict[str, Any] = {}
    if inp.law is not None and inp.law.summary:
        notes.append(f"law: {inp.law.summary}")
    if inp.integrator is not None:
        notes.append("integrator: " + inp.integrator[0])
        figures["integrator"] = inp.integrator[1]
    notes.append(_phase_note(inp, figures))
    singular = any(not np.isfinite(c.rho_frozen) for c in checks)
    if inp.rehearsal is not None and not singular:
        findings += _rehearsal_part(inp, inp.rehearsal, figures, notes)
    if inp.trajectory is not None and inp.task.m < inp.robot.nv and not singular:
        findings += _posture_findings(inp, figures, notes)
    if not singular and checks and inp.gains is not None and inp.law is None:
        _, _, Ad, Bd = linearise_plant(inp.robot, inp.motors, checks[0].q, inp.T)
        _, _, Jt = inp.task.kinematics(checks[0].q)
        model = LoopModel(Ad, Bd, np.array(Jt), inp.T, inp.gains, 1.0 / 8.0)
        notes.append(
            "consequents spread by 2 v_max (the most the projection of anti_windup allows) "
            f"would leave the loop a margin of: {_projection_note(inp, model)}"
        )
    findings.sort(key=lambda f: LEVELS.index(f.level))
    if findings:
        verdict, reason = findings[0].level, findings[0].text
    else:
        verdict, reason = "stable", _stable_reason(inp, checks)
    return StabilityReport(verdict, reason, checks, inp.T, tuple(findings), tuple(notes),
                           inp.not_modelled, figures, inp.law is None)  # fmt: skip


def _rehearsal_part(
    inp: CheckInputs, reh: Rehearsal, figures: dict[str, Any], notes: list[str]
) -> list[Finding]:
    """The rehearsal's note and findings, and (with an estimator) the learned premise's."""
    figures["first_tick_voltage_ratio"] = reh.first_ratio
    figures["rehearsal_saturation"] = reh.saturation
    estimator = (
        f", estimator output up to {100 * reh.f_peak:.0f} % of v_max" if inp.law is None else ""
    )
    notes.append(
        f"rehearsal (the first {reh.horizon:g} s on the nominal model): first tick at "
        f"{100 * reh.first_ratio:.0f} % of v_max, saturated in {100 * reh.saturation:.1f} % "
        f"of the ticks after {reh.settle:g} s{estimator}, error {1e3 * reh.error_end:.3g} mm at "
        "the end"
    )
    found = _rehearsal_findings(inp, reh)
    if not reh.stopped:
        found += _premise_part(inp, reh, figures, notes)
    return found
