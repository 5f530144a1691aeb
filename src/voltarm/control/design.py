"""Gains from the model: the voltage scale of the generalised law and ``controller.gains: auto``.

**Why the paper's gains do not carry over.** The paper's law (16),
``v = Jh^-1 (A_d + kd ed + kp e) + f``, adds a joint *acceleration* to a *voltage*: its
gains carry the SCARA's units. With the current in steady state (``R I = v - Kb qd / r``) joint i
accelerates by ``Km / (r R (D_ii + J / r^2))`` per volt, so the same ``kd`` makes a voltage loop
``1 / sigma_i`` times stiffer on a joint whose

    sigma_i = r_i R_i (D_ii(q) + J_i / r_i^2) / Km_i        [V s^2/rad, or V s^2/m]

is small (light gears, a light link), and the same ``alpha`` adapts ``1 / sigma_i`` times faster.

**The generalised law.** voltarm's controller multiplies the law's two solved columns by a
per-joint voltage scale ``Sigma = diag(sigma_i)``:

    v = Sigma Jh^-1 (A_d + kd ed + kp e) + f,     s = Sigma Jh^-1 (edd + kd ed + kp e)

With ``Sigma`` equal to the nominal ``sigma_i`` the unmodelled rest (back-EMF, gravity, coupling,
friction) is all the estimator has to learn, and once it has (``s -> 0``) the task error obeys the
paper's error dynamics (30), ``edd + kd ed + kp e = 0``, on every arm. ``Sigma = 1`` (the
default) is the paper's law exactly; the shipped SCARA configs keep it.

**The rule of ``gains: auto``** (for a sampling period T and the nominal motors):

1. ``Sigma`` from the nominal model at the initial configuration (``voltage_scale: model``).
2. The velocity loop's bandwidth is limited by the delay the law does not model: half a sampling
   period of zero-order hold and the armature's lag ``tau_e = L / R`` (the law treats the voltage
   as an acceleration). ``kd = KAPPA / (T / 2 + max tau_e)`` keeps the phase lost in that delay at
   ``KAPPA`` = 0.5 rad at the loop's crossover; ``kp = kd^2 / 4`` makes (30) critically damped.
3. The estimator is an integrator of ``s`` whose gain per tick is ``alpha sum_l w_l^2`` (eq. 29;
   ``sum_l w_l^2`` is 1/8 at the centre of the sets, 1 at worst). With ``Sigma`` exact, a change
   of f comes back in s one to two ticks and ``tau_e`` later, so ``alpha = ALPHA_RATE T / (T +
   max tau_e)`` keeps the worst-case loop gain well below the 1 at which such a delayed integrator
   oscillates.
4. A redundant arm (more joints than task coordinates) gets a critically damped posture in the
   null space at a fifth of the velocity loop's rate, stiff enough for gravity not to pull the
   self-motion away: ``k_null = (kd / 5)^2``, ``d_null = 2 kd / 5``.
5. The sampled-data loop linearised at the start and along the path
   (:mod:`voltarm.analysis.stability`) must decay, also in the worst case of the estimator
   (``sum_l w_l^2 = 1``). While it does not, the bandwidth is scaled by the next factor of
   :data:`FACTORS` (1/2, then 2, then smaller): kd, alpha and d_null by the factor, kp and
   k_null by its square.

7. The premise sets (``membership``) must be wide against the errors: narrow sets make the
   estimator's output change steeply with the errors, a feedback of its own (0.3 times the
   paper's sets made the SO-101 leave a joint limit, 0.1 times made the UR5 diverge), while
   sets 1 to 10 times the paper's tracked identically to 0.1 um on the UR5, the SO-101 and the
   SCARA. So the paper's sets (e 0.1, ed 0.5, edd 5) are kept, and widened in proportion where
   the path is larger, faster or accelerates harder than the paper's circle; never narrowed.

Values that the configuration sets explicitly are kept; the chosen ones are stated in the run's
``config.yaml`` and ``summary.json``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.analysis.loop_model import LoopGains
from voltarm.control.premise_sets import PAPER_SETS, premise_widths, widen_for_projection
from voltarm.errors import ConfigError
from voltarm.robot import Robot, Task

FloatArray = np.ndarray

#: Phase lost in the unmodelled delay at the velocity loop's crossover [rad] (rule 2).
KAPPA = 0.5
#: Worst-case estimator gain per tick relative to ``T / (T + tau_e)`` (rule 3).
ALPHA_RATE = 0.5
#: Bandwidth factors tried in turn until the linearised loop decays (rule 5): kd, alpha and the
#: null-space damping scale with the factor, kp and the null-space gain with its square.
FACTORS = (1.0, 0.5, 2.0, 0.25, 0.125, 0.0625, 0.03125)


def model_voltage_scale(robot: Robot, motors: MotorBank, q: FloatArray) -> FloatArray:
    """``Sigma = diag(r R / Km) (D(q) + diag(J / r^2))`` [V s^2/rad or V s^2/m], n x n.

    The voltages that accelerate the nominal arm at rest by a unit joint acceleration with the
    current in steady state; its diagonal is ``sigma_i = r_i R_i (D_ii + J_i / r_i^2) / Km_i``.

    Args:
        robot: The nominal rigid body.
        motors: The nominal motors.
        q: The configuration (the initial one in a run).
    """
    D = robot.mass_matrix(np.asarray(q, dtype=float))
    r = np.asarray(motors.r)
    inertia = D + np.diag(np.asarray(motors.J) / r**2)
    gain = r * np.asarray(motors.R) / np.asarray(motors.Km)
    return np.asarray(gain[:, None] * inertia, dtype=float)


def voltage_scale_matrix(value: Any, robot: Robot, motors: MotorBank, q: FloatArray) -> FloatArray:
    """``controller.voltage_scale`` as an n x n matrix [V s^2/rad or V s^2/m].

    Args:
        value: A number (``c I``), n numbers (a diagonal), an n x n matrix, or ``"model"``
            (:func:`model_voltage_scale` at ``q``).
        robot, motors: The nominal model.
        q: The configuration for ``"model"``.

    Raises:
        ConfigError: On a wrong shape, a non-finite entry, or a diagonal that is not positive.
    """
    n = robot.nv
    if isinstance(value, str):
        if value != "model":
            raise ConfigError(f"controller.voltage_scale: {value!r}; valid: a number, a list, "
                              "a matrix, or model")  # fmt: skip
        return model_voltage_scale(robot, motors, q)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"controller.voltage_scale: not a number, a list of {n} or an {n} x {n} matrix"
        ) from exc
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.shape == (n,):
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise ConfigError(
            f"controller.voltage_scale: shape {arr.shape} for {n} joints "
            f"({', '.join(robot.joint_names)}); give a number, {n} values or an {n} x {n} matrix"
        )
    if not np.all(np.isfinite(arr)):
        raise ConfigError("controller.voltage_scale: every entry must be finite")
    if not np.all(np.diag(arr) > 0):
        raise ConfigError(
            "controller.voltage_scale: its diagonal must be positive [V s^2/rad] (it turns each "
            "joint's acceleration into that joint's voltage)"
        )
    return arr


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
    """Choose the paper's gains from the nominal model and the sampling period (module rule).

    Args:
        robot, motors: The controller's nominal model.
        task: The tracked coordinates.
        sampling_period: T [s].
        q0: The initial configuration.
        jacobian_scale: The controller's ``Jh = jacobian_scale J``.
        exact, damping: The controller's inverse of Jh.
        fixed: Values the configuration sets (``kp``, ``kd``, ``alpha``, ``voltage_scale``,
            ``k_null``, ``d_null``); they are kept.
        configurations: Further configurations along the path for the check (rule 5).
        delay: The sensor's delay [ticks] (rules 2 and 4, and the check).

    Returns:
        The chosen gains.
    """
    from voltarm.analysis.loop_model import linearise_plant
    from voltarm.analysis.stability import check_at

    fixed = dict(fixed or {})
    T = float(sampling_period)
    tau_e = float(np.max(np.asarray(motors.L) / np.asarray(motors.R)))
    lag = T / 2.0 + tau_e + delay * T  # hold, armature, sensor
    sigma = voltage_scale_matrix(fixed.get("voltage_scale", "model"), robot, motors, q0)
    kd = float(fixed.get("kd", KAPPA / lag))
    kp = float(fixed.get("kp", kd * kd / 4.0))
    alpha = float(fixed.get("alpha", ALPHA_RATE * T / (T + tau_e + delay * T)))
    redundant = task.m < robot.nv
    k_null = float(fixed.get("k_null", (kd / 5.0) ** 2 if redundant else 0.0))
    d_null = float(fixed.get("d_null", 2.0 * kd / 5.0 if redundant else 0.0))
    qs = [np.asarray(q0, dtype=float), *[np.asarray(q, dtype=float) for q in configurations]]
    plants = [linearise_plant(robot, motors, q, T) for q in qs]
    rule_values = (kp, kd, alpha, k_null, d_null)
    keys = ("kp", "kd", "alpha", "k_null", "d_null")
    scalable = any(key not in fixed for key in keys)
    tried: list[tuple[float, float, float, float, tuple[float, ...]]] = []
    passed = False
    for factor in FACTORS if scalable else (1.0,):
        values = tuple(
            v if key in fixed else v * factor**power
            for v, key, power in zip(rule_values, keys, (2, 1, 1, 2, 1), strict=True)
        )
        gains = LoopGains(values[0], values[1], values[2], jacobian_scale, np.array(sigma),
                          exact, damping, values[3], values[4], delay)  # fmt: skip
        checks = [
            check_at(robot, motors, task, T, q, gains, plant=lin)
            for q, lin in zip(qs, plants, strict=True)
        ]
        worst = max(max(c.rho_frozen, c.rho, c.rho_worst) for c in checks)
        rho = max(c.rho for c in checks)
        rho_worst = max(c.rho_worst for c in checks)
        tried.append((worst, factor, rho, rho_worst, values))
        if worst < 1.0:
            passed = True
            break
    # none decays: keep the factor whose loop grows least, and say so
    worst, factor, rho, rho_worst, values = tried[-1] if passed else min(tried)
    kp, kd, alpha, k_null, d_null = values
    backoffs = FACTORS.index(factor)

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
            f"{worst:.4g}, at factor {factor:g})"
            if scalable
            else f"; every gain comes from the config and its linearised loop grows ({worst:.4g})"
        )
    elif factor != 1.0:
        tail = f"; the rule's bandwidth scaled by {factor:g} for the linearised loop to decay"
    else:
        tail = ""
    rule = "; ".join(parts) + tail
    return AutoGains(
        kp, kd, alpha, tuple(tuple(float(v) for v in row) for row in sigma), k_null, d_null,
        backoffs, rho, rho_worst, rule, passed,
    )  # fmt: skip


def resolve_gains(
    params: Any,
    robot: Robot,
    motors: MotorBank,
    task: Task,
    sampling_period: float,
    q0: FloatArray,
    configurations: Sequence[FloatArray] = (),
    path_scale: tuple[float, float, float] | None = None,
    delay: int = 0,
) -> tuple[Any, AutoGains | None]:
    """The paper's controller's parameters with ``gains: auto`` and ``voltage_scale: model``
    resolved to numbers at the initial configuration.

    Args:
        params: :class:`~voltarm.control.fuzzy_task_space.FuzzyTaskSpaceParams`.
        robot, motors, task, sampling_period, q0, configurations: As for :func:`auto_gains`.
        path_scale: The desired path's size [m] (its bounding box's diagonal), largest speed
            [m/s] and largest acceleration [m/s^2], for the premise sets (rule 7).
        delay: The sensor's delay [ticks].

    Returns:
        The resolved parameters and, with ``gains: auto``, what was chosen.
    """
    if params.gains != "auto":
        if params.voltage_scale == "model":
            scale = model_voltage_scale(robot, motors, q0)
            return params.model_copy(update={"voltage_scale": scale.tolist()}), None
        voltage_scale_matrix(params.voltage_scale, robot, motors, q0)  # checked before the run
        return params, None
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
    m, n = task.m, robot.nv
    inverse = params.inverse
    if inverse == "auto":
        inverse = "exact" if m == n and params.damping == 0.0 else "dls"
    chosen = auto_gains(
        robot, motors, task, sampling_period, q0,
        jacobian_scale=float(params.jacobian_scale), exact=inverse == "exact",
        damping=float(params.damping), fixed=fixed, configurations=configurations, delay=delay,
    )  # fmt: skip
    null = ns.model_copy(update={"gain": chosen.k_null, "damping": chosen.d_null})
    update: dict[str, Any] = {
        "kp": chosen.kp, "kd": chosen.kd, "alpha": chosen.alpha,
        "voltage_scale": [list(row) for row in chosen.voltage_scale], "null_space": null,
    }  # fmt: skip
    if "membership" not in params.model_fields_set:
        widths = premise_widths(path_scale) if path_scale is not None else PAPER_SETS
        premise = params.premise if params.premise != "auto" else ("task" if m == n else "joint")
        gains = LoopGains(
            chosen.kp, chosen.kd, chosen.alpha, float(params.jacobian_scale),
            np.array(chosen.voltage_scale), inverse == "exact", float(params.damping),
            chosen.k_null, chosen.d_null, delay, premise == "joint",
        )  # fmt: skip
        qs = [q0, *list(configurations)[3::4]]
        widths, factors = widen_for_projection(robot, motors, task, sampling_period, qs, gains,
                                               widths)  # fmt: skip
        sets = {
            name: {"center": width, "width": width}
            for name, width in zip(("e", "ed", "edd"), widths, strict=True)
        }
        update["membership"] = type(params.membership).model_validate(sets)
        said = ", ".join(
            f"{name} {w:.3g}" for name, w in zip(("e", "ed", "edd"), widths, strict=True)
        )
        wider = [f"{name} x {k:.3g}" for name, k in zip(("e", "ed", "edd"), factors, strict=True)
                 if k > 1.0]  # fmt: skip
        why = f"; widened ({', '.join(wider)}, rule 8)" if wider else ""
        chosen = replace(chosen, rule=chosen.rule + f"; premise sets {said} (rule 7{why})",
                         membership=widths)  # fmt: skip
    return params.model_copy(update=update), chosen
