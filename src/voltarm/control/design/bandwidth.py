"""Rules 2 to 4 and 6 of ``gains: auto`` (docs/gains.md, section 3): the paper's gains from the
nominal model and the sampling period, and the back-off until the linearised loop decays.

**Why the paper's gains do not carry over.** The paper's law (16),
``v = Jh^-1 (A_d + kd ed + kp e) + f``, adds a joint *acceleration* to a *voltage*: its
gains carry the SCARA's units. With the current in steady state (``R I = v - Kb qd / r``) joint i
accelerates by ``Km / (r R (D_ii + J / r^2))`` per volt, so the same ``kd`` makes a voltage loop
``1 / sigma_i`` times stiffer on a joint whose ``sigma_i = r_i R_i (D_ii(q) + J_i / r_i^2) /
Km_i`` is small, and the same ``alpha`` adapts ``1 / sigma_i`` times faster. With the voltage
scale ``Sigma`` of rule 1 (:mod:`voltarm.control.design.voltage_scale`) the gains are rates of
the paper's error dynamics (30), ``edd + kd ed + kp e = 0``, on every arm.

2. **kd from the delay the law does not model**: half a sampling period of zero-order hold, the
   armature's lag ``tau_e = L / R`` and the sensor's delay of d ticks,
   ``kd = KAPPA / (T / 2 + max tau_e + d T)`` (:data:`KAPPA` = 0.5 rad of phase at crossover).
3. **kp for critical damping** of (30): ``kp = kd^2 / 4``.
4. **alpha from the estimator's loop**, an integrator of ``s`` delayed by
   ``1 + tau_e / T + d`` ticks: ``alpha = ALPHA_RATE T / (T + max tau_e + d T)``.
5. (start) A redundant arm's null-space posture at a fifth of the velocity loop's rate,
   ``k_null = (kd / 5)^2``, ``d_null = 2 kd / 5`` (stiffened later by
   :mod:`voltarm.control.design.null_space`).
6. **The check decides**: the sampled-data loop linearised at the start and along the path
   (:mod:`voltarm.analysis.stability`) must decay with the estimator frozen, at the centre of
   its sets and in its worst case (``sum_l w_l^2 = 1``); while it does not, the bandwidth is
   scaled by the next factor of :data:`FACTORS` (kd, alpha and d_null by the factor, kp and
   k_null by its square); when none makes it decay, the least growing one is kept.

Values that the configuration sets explicitly are kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.analysis.loop_model import LoopGains
from voltarm.control.design.voltage_scale import voltage_scale_matrix
from voltarm.robot import Robot, Task

FloatArray = np.ndarray

#: Phase lost in the unmodelled delay at the velocity loop's crossover [rad] (rule 2).
KAPPA = 0.5
#: Worst-case estimator gain per tick relative to ``T / (T + tau_e)`` (rule 4).
ALPHA_RATE = 0.5
#: Bandwidth factors tried in turn until the linearised loop decays (rule 6): kd, alpha and the
#: null-space damping scale with the factor, kp and the null-space gain with its square.
FACTORS = (1.0, 0.5, 2.0, 0.25, 0.125, 0.0625, 0.03125)
#: The rule's gains in the order of its values, and the power of the factor each scales with.
_KEYS = ("kp", "kd", "alpha", "k_null", "d_null")
_POWERS = (2, 1, 1, 2, 1)


@dataclass(frozen=True)
class AutoGains:
    """What ``gains: auto`` chose, and why.

    Attributes:
        kp, kd, alpha: The gains. voltage_scale: ``Sigma`` per joint.
        k_null, d_null: Null-space gains (0 for a non-redundant task).
        backoffs: The index in :data:`FACTORS` of the factor applied.
        decays: Whether the linearised loop decays at the chosen gains (frozen, adaptive and
            worst case); when no factor made it decay, the least growing one is kept.
        spectral_radius: The linearised loop's radius (estimator at the centre), worst-case radius.
        rule: One line that says how they were chosen.
    """

    kp: float
    kd: float
    alpha: float
    voltage_scale: tuple[tuple[float, ...], ...]
    k_null: float
    d_null: float
    backoffs: int
    spectral_radius: float
    spectral_radius_worst: float
    rule: str
    decays: bool = True
    membership: tuple[float, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "kp": self.kp, "kd": self.kd, "alpha": self.alpha,
            "voltage_scale": [list(row) for row in self.voltage_scale],
            "null_space_gain": self.k_null,
            "null_space_damping": self.d_null, "backoffs": self.backoffs,
            "spectral_radius": self.spectral_radius,
            "spectral_radius_worst": self.spectral_radius_worst, "rule": self.rule,
            "decays": self.decays, "membership": list(self.membership),
        }  # fmt: skip


def _rule_values(
    motors: MotorBank, T: float, delay: int, redundant: bool, fixed: dict[str, Any]
) -> tuple[float, float, float, float, float]:
    """Rules 2 to 5 at factor 1: ``(kp, kd, alpha, k_null, d_null)``, values of ``fixed`` kept."""
    tau_e = float(np.max(np.asarray(motors.L) / np.asarray(motors.R)))
    lag = T / 2.0 + tau_e + delay * T  # hold, armature, sensor
    kd = float(fixed.get("kd", KAPPA / lag))
    kp = float(fixed.get("kp", kd * kd / 4.0))
    alpha = float(fixed.get("alpha", ALPHA_RATE * T / (T + tau_e + delay * T)))
    k_null = float(fixed.get("k_null", (kd / 5.0) ** 2 if redundant else 0.0))
    d_null = float(fixed.get("d_null", 2.0 * kd / 5.0 if redundant else 0.0))
    return kp, kd, alpha, k_null, d_null


@dataclass(frozen=True)
class _Trial:
    """One bandwidth factor of rule 6 and what the check found."""

    worst: float
    factor: float
    rho: float
    rho_worst: float
    values: tuple[float, ...]


def _back_off(
    robot: Robot, motors: MotorBank, task: Task, T: float, qs: list[FloatArray],
    rule_values: tuple[float, ...], fixed: dict[str, Any], make_gains: Any,
) -> tuple[_Trial, bool]:  # fmt: skip
    """Rule 6: the first factor of :data:`FACTORS` whose linearised loop decays at every
    configuration, or the least growing one; and whether it decays."""
    from voltarm.analysis.loop_model import linearise_plant
    from voltarm.analysis.stability import check_at

    plants = [linearise_plant(robot, motors, q, T) for q in qs]
    scalable = any(key not in fixed for key in _KEYS)
    tried: list[tuple[float, float, float, float, tuple[float, ...]]] = []
    for factor in FACTORS if scalable else (1.0,):
        values = tuple(
            v if key in fixed else v * factor**power
            for v, key, power in zip(rule_values, _KEYS, _POWERS, strict=True)
        )
        gains = make_gains(values)
        checks = [
            check_at(robot, motors, task, T, q, gains, plant=lin)
            for q, lin in zip(qs, plants, strict=True)
        ]
        worst = max(max(c.rho_frozen, c.rho, c.rho_worst) for c in checks)
        rho = max(c.rho for c in checks)
        rho_worst = max(c.rho_worst for c in checks)
        tried.append((worst, factor, rho, rho_worst, values))
        if worst < 1.0:
            return _Trial(*tried[-1]), True
    # none decays: keep the factor whose loop grows least, and say so
    return _Trial(*min(tried)), False


def _rule_text(
    fixed: dict[str, Any], delay: int, redundant: bool, trial: _Trial, passed: bool
) -> str:
    """One line that says how the gains were chosen."""
    kp, kd, alpha, k_null, d_null = trial.values

    def said(key: str, text: str, value: float, unit: str) -> str:
        return f"{key} = {value:.4g}{unit} (" + ("from the config" if key in fixed else text) + ")"

    parts = [
        "Sigma "
        + ("from the config" if "voltage_scale" in fixed else "= diag(r R/Km) (D + J/r^2) at q0"),
        said("kd", f"{KAPPA}/(T/2 + L/R" + (" + d T" if delay else "") + ")", kd, " 1/s"),
        said("kp", "kd^2/4", kp, " 1/s^2"),
        said("alpha", f"{ALPHA_RATE} T/(T + L/R" + (" + d T" if delay else "") + ")", alpha, ""),
    ]
    if redundant:
        parts.append(said("k_null", "(kd/5)^2", k_null, " 1/s^2"))
        parts.append(said("d_null", "2 kd/5", d_null, " 1/s"))
    if not passed:
        tail = (
            f"; no bandwidth factor made the linearised loop decay (least growth, spectral radius "
            f"{trial.worst:.4g}, at factor {trial.factor:g})"
            if any(key not in fixed for key in _KEYS)
            else f"; every gain comes from the config and its linearised loop grows "
            f"({trial.worst:.4g})"
        )
    elif trial.factor != 1.0:
        tail = f"; the rule's bandwidth scaled by {trial.factor:g} for the linearised loop to decay"
    else:
        tail = ""
    return "; ".join(parts) + tail


def auto_gains(
    robot: Robot,
    motors: MotorBank,
    task: Task,
    sampling_period: float,
    q0: FloatArray,
    *,
    jacobian_scale: float = 1.0,
    exact: bool = True,
    damping: float = 0.0,
    fixed: dict[str, Any] | None = None,
    configurations: Sequence[FloatArray] = (),
    delay: int = 0,
) -> AutoGains:
    """Choose the paper's gains from the nominal model and the sampling period (rules 1 to 4,
    the start of 5, and 6).

    Args:
        robot, motors: The controller's nominal model.
        task: The tracked coordinates.
        sampling_period: T [s].
        q0: The initial configuration.
        jacobian_scale: The controller's ``Jh = jacobian_scale J``.
        exact, damping: The controller's inverse of Jh.
        fixed: Values the configuration sets (``kp``, ``kd``, ``alpha``, ``voltage_scale``,
            ``k_null``, ``d_null``); they are kept.
        configurations: Further configurations along the path for the check (rule 6).
        delay: The sensor's delay [ticks] (rules 2, 4 and 6).

    Returns:
        The chosen gains.
    """
    fixed = dict(fixed or {})
    T = float(sampling_period)
    sigma = voltage_scale_matrix(fixed.get("voltage_scale", "model"), robot, motors, q0)
    redundant = task.m < robot.nv
    rule_values = _rule_values(motors, T, delay, redundant, fixed)
    qs = [np.asarray(q0, dtype=float), *[np.asarray(q, dtype=float) for q in configurations]]

    def make_gains(values: tuple[float, ...]) -> LoopGains:
        return LoopGains(values[0], values[1], values[2], jacobian_scale, np.array(sigma),
                         exact, damping, values[3], values[4], delay)  # fmt: skip

    trial, passed = _back_off(robot, motors, task, T, qs, rule_values, fixed, make_gains)
    kp, kd, alpha, k_null, d_null = trial.values
    return AutoGains(
        kp, kd, alpha, tuple(tuple(float(v) for v in row) for row in sigma), k_null, d_null,
        FACTORS.index(trial.factor), trial.rho, trial.rho_worst,
        _rule_text(fixed, delay, redundant, trial, passed), passed,
    )  # fmt: skip
