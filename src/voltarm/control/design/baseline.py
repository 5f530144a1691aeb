"""What the baselines' rules of ``gains: auto`` share (docs/gains.md, section 7).

Each baseline's rule lives in its own module (``voltarm.control.task_pd`` and the others); they
choose from the same nominal model and the same sampling period as the paper's controller's
rule (:mod:`voltarm.control.design.bandwidth`):

- the **velocity loop's rate** from the delay the laws do not model, half a sampling period of
  zero-order hold, the armature's lag ``tau_e = L / R`` and the sensor's delay of d ticks:
  ``kd = KAPPA / (T / 2 + max tau_e + d T)`` (:func:`velocity_rate`; 143 1/s for T = 1 ms and
  the reference motor);
- the **voltage scale** ``Sigma = diag(r R / Km) (D(q0) + diag(J / r^2))`` where a law adds an
  acceleration to a voltage (:mod:`voltarm.control.design.voltage_scale`);
- a redundant arm's **null-space posture** at a fifth of the velocity loop's rate,
  ``k_null = (kd/5)^2``, ``d_null = 2 kd/5``, stiffened while the law's ideal closed loop comes
  close to a joint limit (:func:`stiffen_posture`);
- **the check decides**: the law's sampled-data loop linearised at the start and along the
  path (:mod:`voltarm.analysis.law_loop`) must decay; while it does not, the rule's bandwidth is
  scaled by the next factor of :data:`~voltarm.control.design.bandwidth.FACTORS`
  (:func:`back_off`), each value with its own power of the factor.

Values that the configuration sets are kept; what was chosen is a :class:`BaselineGains`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.analysis.law_loop import LawAt, law_radius
from voltarm.analysis.loop_model import linearise_plant
from voltarm.analysis.posture import LIMIT_MARGIN, IdealMode, PostureCheck
from voltarm.control.base import ControllerSetting
from voltarm.control.design.bandwidth import FACTORS, KAPPA
from voltarm.control.design.null_space import STIFFEN_STEPS

FloatArray = np.ndarray

#: The null-space posture's rate against the velocity loop's (rule 5 of the paper's controller).
NULL_RATE = 0.2


def velocity_rate(motors: MotorBank, sampling_period: float, delay: int = 0) -> float:
    """``kd = KAPPA / (T / 2 + max L/R + d T)`` [1/s]: 0.5 rad of phase lost at the velocity
    loop's crossover to the hold, the armature and the sensor's delay."""
    tau_e = float(np.max(np.asarray(motors.L) / np.asarray(motors.R)))
    return KAPPA / (sampling_period / 2.0 + tau_e + delay * sampling_period)


@dataclass(frozen=True)
class RuleValue:
    """One value a rule chooses.

    Attributes:
        key: Its config key (``kp``, ``null_space.gain``, ...). value: At factor 1.
        power: How it scales with the bandwidth factor (kd 1, kp 2, a boundary layer -1, a
            bound 0). why: Where it comes from (``kd^2/4``). unit: For the rule's line.
    """

    key: str
    value: float
    power: int
    why: str
    unit: str = ""


@dataclass(frozen=True)
class BaselineGains:
    """What a baseline's ``gains: auto`` chose, and why.

    Attributes:
        controller: The registered name. values: The chosen values by config key.
        voltage_scale: ``Sigma`` (None: the law has none).
        backoffs: The index in :data:`FACTORS` of the factor applied.
        spectral_radius: The linearised loop's largest radius at the chosen values.
        decays: Whether it decays (when no factor made it, the least growing one is kept).
        rule: One line that says how they were chosen.
    """

    controller: str
    values: dict[str, float]
    voltage_scale: tuple[tuple[float, ...], ...] | None
    backoffs: int
    spectral_radius: float
    decays: bool
    rule: str

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "controller": self.controller, **self.values,
            "voltage_scale": None if self.voltage_scale is None
            else [list(row) for row in self.voltage_scale],
            "backoffs": self.backoffs, "spectral_radius": self.spectral_radius,
            "decays": self.decays, "rule": self.rule,
        }  # fmt: skip


def configured(params: Any, keys: Sequence[str]) -> dict[str, Any]:
    """The values of ``keys`` that the configuration sets (``null_space.gain`` for the nested
    ones; ``voltage_scale`` unless ``model``), which a rule keeps."""
    out: dict[str, Any] = {}
    for key in keys:
        head, _, tail = key.partition(".")
        if head not in params.model_fields_set:
            continue
        value = getattr(params, head)
        if tail:
            if tail not in value.model_fields_set:
                continue
            value = getattr(value, tail)
        if key == "voltage_scale" and value == "model":
            continue
        out[key] = value
    return out


@dataclass(frozen=True)
class LoopPoints:
    """The configurations a rule checks (the start first) with their linearised plants and
    task Jacobians, computed once for every factor tried."""

    qs: tuple[FloatArray, ...]
    plants: tuple[tuple[FloatArray, FloatArray, FloatArray, FloatArray], ...]
    jacobians: tuple[FloatArray, ...]
    delay: int

    @classmethod
    def of(cls, setting: ControllerSetting) -> LoopPoints:
        """The start and the configurations along the path of ``setting``."""
        qs = (np.asarray(setting.q0, dtype=float),
              *(np.asarray(q, dtype=float) for q in setting.configurations))  # fmt: skip
        plants = tuple(linearise_plant(setting.robot, setting.motors, q, setting.sampling_period)
                       for q in qs)  # fmt: skip
        jts = tuple(np.array(setting.task.kinematics(q)[2]) for q in qs)
        return cls(qs, plants, jts, setting.delay)

    def radius(self, law_at: LawAt) -> float:
        """The largest radius of the law's loop over the configurations (inf: not finite)."""
        worst = 0.0
        for q, (_, _, Ad, Bd), Jt in zip(self.qs, self.plants, self.jacobians, strict=True):
            try:
                rho = law_radius(Ad, Bd, law_at(q, Jt), self.delay)
            except np.linalg.LinAlgError:
                rho = float("inf")
            worst = max(worst, rho)
        return worst


def back_off(
    rule: Sequence[RuleValue], fixed: Mapping[str, Any],
    radius: Callable[[dict[str, float]], float],
) -> tuple[dict[str, float], int, float, bool]:  # fmt: skip
    """The first factor of :data:`FACTORS` at which ``radius`` of the rule's values is below 1
    (values of ``fixed`` kept, the others times the factor to their power), or the least
    growing one.

    Returns:
        The values by key, the factor's index, the radius there, and whether it decays.
    """
    scalable = any(r.key not in fixed and r.power != 0 for r in rule)
    tried: list[tuple[float, int, dict[str, float]]] = []
    for index, factor in enumerate(FACTORS if scalable else (1.0,)):
        values = {
            r.key: float(fixed[r.key]) if r.key in fixed else r.value * factor**r.power
            for r in rule
        }
        rho = radius(values)
        tried.append((rho, index, values))
        if rho < 1.0:
            return values, index, rho, True
    rho, index, values = min(tried, key=lambda item: item[0])
    return values, index, rho, False


def stiffen_posture(
    values: dict[str, float], motion: Callable[[dict[str, float]], PostureCheck],
    decays: Callable[[dict[str, float]], bool], fixed: bool,
) -> tuple[dict[str, float], PostureCheck, int]:  # fmt: skip
    """Rule 5's stiffening for a baseline: while the law's ideal closed loop comes closer to a
    joint limit than ``2 LIMIT_MARGIN`` of the joint's range, ``null_space.gain`` times 4 and
    ``null_space.damping`` times 2 (critically damped still), as long as the loop still decays
    and the margin grows (at most :data:`STIFFEN_STEPS` times; never when the config sets them).

    Returns:
        The values, the ideal loop's motion with them, and how many times it was stiffened.
    """
    now = motion(values)
    steps = 0
    while not fixed and now.margin < 2.0 * LIMIT_MARGIN and steps < STIFFEN_STEPS:
        trial = dict(values)
        trial["null_space.gain"] *= 4.0
        trial["null_space.damping"] *= 2.0
        if not decays(trial):
            break
        new = motion(trial)
        if new.margin <= now.margin:
            break
        values, now, steps = trial, new, steps + 1
    return values, now, steps


def rule_line(
    head: str, rule: Sequence[RuleValue], values: Mapping[str, float], fixed: Mapping[str, Any],
    backoff: int, rho: float, decays: bool,
) -> str:  # fmt: skip
    """One line that says how the values were chosen."""
    parts = [head] if head else []
    for r in rule:
        why = "from the config" if r.key in fixed else r.why
        parts.append(f"{r.key} = {values[r.key]:.4g}{r.unit} ({why})")
    line = "; ".join(parts)
    if not decays:
        line += (
            f"; no bandwidth factor made the linearised loop decay (least growth, spectral "
            f"radius {rho:.4g}, at factor {FACTORS[backoff]:g})"
        )
    elif backoff:
        line += (
            f"; the rule's bandwidth scaled by {FACTORS[backoff]:g} for the linearised loop to "
            "decay"
        )
    return line


def null_rule(kd: float, redundant: bool) -> list[RuleValue]:
    """Rule 5's start for a redundant arm (nothing otherwise)."""
    if not redundant:
        return []
    return [
        RuleValue("null_space.gain", (NULL_RATE * kd) ** 2, 2, "(kd/5)^2", " 1/s^2"),
        RuleValue("null_space.damping", 2.0 * NULL_RATE * kd, 1, "2 kd/5", " 1/s"),
    ]


def with_values(params: Any, values: Mapping[str, Any]) -> Any:
    """``params`` with ``values`` by config key (``null_space.gain`` into its section)."""
    update: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for key, value in values.items():
        head, _, tail = key.partition(".")
        if tail:
            nested.setdefault(head, {})[tail] = value
        else:
            update[key] = value
    for head, sub in nested.items():
        update[head] = getattr(params, head).model_copy(update=sub)
    return params.model_copy(update=update)


@dataclass(frozen=True)
class Rule:
    """A baseline's rule for one run, as its module states it.

    Attributes:
        controller: The registered name. head: The rule's first words (the voltage scale's).
        values: The values it chooses at factor 1.
        fixed: The values the configuration sets (kept).
        law_at: The law linearised, ``values -> (q, Jt) -> LinearLaw``.
        ideal: The law's ideal closed loop for a redundant arm's posture,
            ``values -> (LoopGains, mode)``; None: no null space.
        voltage_scale: ``Sigma`` (None: the law has none); stored with the values.
    """

    controller: str
    head: str
    values: tuple[RuleValue, ...]
    fixed: Mapping[str, Any]
    law_at: Callable[[dict[str, float]], LawAt]
    ideal: Callable[[dict[str, float]], tuple[Any, IdealMode]] | None = None
    voltage_scale: FloatArray | None = None


def apply_rule(
    params: Any, setting: ControllerSetting, rule: Rule
) -> tuple[Any, BaselineGains, PostureCheck | None]:
    """Back off until the linearised loop decays, stiffen a redundant arm's posture, and state
    the choice.

    Returns:
        The parameters with the chosen values (``voltage_scale`` as numbers), what was chosen,
        and the ideal loop's joint motion (None without a null space).
    """
    from voltarm.analysis.posture import ideal_motion

    points = LoopPoints.of(setting)

    def radius(values: dict[str, float]) -> float:
        return points.radius(rule.law_at(values))

    values, backoff, rho, decays = back_off(rule.values, rule.fixed, radius)
    line = rule_line(rule.head, rule.values, values, rule.fixed, backoff, rho, decays)
    motion = None
    if rule.ideal is not None and setting.trajectory is not None:
        ideal = rule.ideal
        ns = params.null_space
        posture = None if ns.posture is None else np.asarray(ns.posture, dtype=float)

        def move(vals: dict[str, float]) -> PostureCheck:
            gains, mode = ideal(vals)
            return ideal_motion(setting.robot, setting.motors, setting.task,
                                setting.trajectory, gains, setting.q0, setting.duration, posture,
                                mode=mode)  # fmt: skip

        set_null = "null_space.gain" in rule.fixed or "null_space.damping" in rule.fixed
        values, motion, steps = stiffen_posture(values, move, lambda v: radius(v) < 1.0, set_null)
        if steps:
            line += (
                f"; null-space posture stiffened {4**steps:g} times (gain "
                f"{values['null_space.gain']:.4g}, damping {values['null_space.damping']:.4g}) "
                f"to keep the joints {100 * motion.margin:.1f} % of their range from the limits"
            )
    update: dict[str, Any] = dict(values)
    sigma = None
    if rule.voltage_scale is not None:
        sigma = tuple(tuple(float(v) for v in row) for row in rule.voltage_scale)
        update["voltage_scale"] = [list(row) for row in sigma]
    chosen = BaselineGains(rule.controller, dict(values), sigma, backoff, rho, decays, line)
    return with_values(params, update), chosen, motion


def kd_why(delay: int) -> str:
    """Where the velocity loop's rate comes from, for the rule's line."""
    return f"{KAPPA}/(T/2 + L/R" + (" + d T)" if delay else ")")


def scale_head(fixed: Mapping[str, Any]) -> str:
    """The rule's first words: where ``Sigma`` comes from."""
    if "voltage_scale" in fixed:
        return "Sigma from the config"
    return "Sigma = diag(r R/Km) (D + J/r^2) at q0"


def manual_scale(params: Any, setting: ControllerSetting) -> Any:
    """With manual gains: ``voltage_scale: model`` as numbers at the initial configuration,
    any other value checked against the arm."""
    from voltarm.control.design.voltage_scale import model_voltage_scale, voltage_scale_matrix

    robot, motors, q0 = setting.robot, setting.motors, setting.q0
    if params.voltage_scale == "model":
        scale = model_voltage_scale(robot, motors, q0)
        return params.model_copy(update={"voltage_scale": scale.tolist()})
    voltage_scale_matrix(params.voltage_scale, robot, motors, q0)  # checked before the run
    return params
