"""Sizing: a motor from the catalogue and a standard gear for each joint of an arm on its path.

The desired path is followed by inverse kinematics at every :data:`STEP` seconds; the joint
velocities and accelerations come from its central differences and the joint torques from
Pinocchio's inverse dynamics (gravity, inertia, Coriolis). For a motor and a gear ``r`` the
motor must give (docs/model.md, "Sizing")

    Km I = J qdd / r + B qd / r + r tau
    v = R(T) I + L dI/dt + Kb qd / r

and an option is feasible when, each with the ``margin`` to spare, the peak ``|v|`` is within
the motor's nominal voltage, the RMS current (the path repeated) within its continuous current,
and (with thermal data) the steady winding temperature of that RMS current within its limit.
Each joint takes the smallest motor (by stall torque) that has a feasible gear, and of its
feasible gears the least reduction (the largest ``r``: the least reflected inertia ``J / r^2``
for the controller to move, the most speed to spare).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from voltarm.actuators.datasheet import Datasheet, catalogue, load_datasheet
from voltarm.errors import ConfigError
from voltarm.experiment import Experiment
from voltarm.robot.reach import check_path

FloatArray = np.ndarray

#: Spacing of the path's samples [s].
STEP = 0.005
#: Reductions of a revolute joint's gearhead (``r = 1 / N``), the usual planetary ratios.
REDUCTIONS = (5, 7, 10, 14, 20, 28, 40, 50, 70, 100, 140, 200, 280, 400)
#: A prismatic joint's screw leads [m per turn] and the gearheads before them.
LEADS = (0.002, 0.004, 0.005, 0.01, 0.02, 0.04)
SCREW_GEARS = (1, 3, 5, 10)
#: The ambient the windings' temperature is computed at [°C].
AMBIENT = 25.0


@dataclass(frozen=True)
class Demand:
    """What the path asks of the joints: times [s] and (N, n) positions, velocities,
    accelerations and torques [rad, rad/s, rad/s^2, N m; m, m/s, m/s^2, N]."""

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    tau: FloatArray


@dataclass(frozen=True)
class Option:
    """One motor and gear on one joint, and what the path asks of it.

    Attributes:
        motor: The catalogue name. r: The gear ratio (joint/motor). gear: Its label.
        peak_v, rms_v: Voltage [V]. peak_i, rms_i: Current [A]. temperature: The steady
        winding temperature of the RMS current [°C] (nan without thermal data).
        spare: The smallest share left of the voltage, the continuous current and the
            temperature rise (1 - used / allowed). feasible: ``spare >= margin``.
    """

    motor: str
    r: float
    gear: str
    peak_v: float
    rms_v: float
    peak_i: float
    rms_i: float
    temperature: float
    spare: float
    feasible: bool


def demand(exp: Experiment, duration: float | None = None) -> Demand:
    """The joint path of ``exp`` and its torques, sampled every :data:`STEP` seconds.

    Raises:
        TrajectoryError: If the path leaves the arm's reach.
    """
    cfg = exp.loaded.config
    span = float(cfg.duration if duration is None else duration)
    t = np.arange(0.0, span + 0.5 * STEP, STEP)
    X_d = exp.trajectory.evaluate(t)[0]
    q = check_path(exp.task, t, X_d, exp.x0[: exp.robot.nq]).q
    model = exp.robot.model
    qd = np.empty((len(t), model.nv))
    for k in range(len(t)):  # central differences on the configuration space (continuous joints)
        a, b = max(k - 1, 0), min(k + 1, len(t) - 1)
        qd[k] = pin.difference(model, q[a], q[b]) / ((b - a) * STEP)
    qdd = np.gradient(qd, STEP, axis=0, edge_order=2)
    data = model.createData()
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd, strict=True)])
    return Demand(t, q, qd, qdd, tau)


def gears(prismatic: bool) -> list[tuple[float, str]]:
    """``(r, label)`` of the standard gears of a joint."""
    if not prismatic:
        return [(1.0 / n, f"{n}:1") for n in REDUCTIONS]
    return [(lead / (2 * math.pi * g), f"{1e3 * lead:g} mm lead" + (f", {g}:1" if g > 1 else ""))
            for lead in LEADS for g in SCREW_GEARS]  # fmt: skip


def evaluate(name: str, sheet: Datasheet, r: float, label: str, d: Demand, j: int,
             margin: float) -> Option:  # fmt: skip
    """What the path asks of motor ``sheet`` on joint j through gear r."""
    p = sheet.model()
    qd, qdd, tau = d.qd[:, j], d.qdd[:, j], d.tau[:, j]
    current = (p["J"] * qdd / r + p["B"] * qd / r + r * tau) / p["Km"]
    mean_sq = float(np.mean(current**2))
    R = p["R"]
    th = sheet.thermal()
    temperature = math.nan
    used = []
    if th and sheet.max_winding_temperature is not None:
        a, t0, rth = th["tempcoef"], th["reftemp"], th["resistance"]
        # the steady T = Ta + rth R (1 + a (T - t0)) <I^2>, solved for T
        heat = rth * R * mean_sq  # [K] the rise at R
        if 1 - heat * a > 0:
            temperature = (AMBIENT + heat * (1 - a * t0)) / (1 - heat * a)
            R = R * (1 + a * (temperature - t0))
        else:
            temperature = math.inf  # thermal runaway: R(T) heats faster than the node cools
        used.append((temperature - AMBIENT) / (sheet.max_winding_temperature - AMBIENT))
    volts = R * current + p["L"] * np.gradient(current, STEP) + p["Kb"] * qd / r
    peak_v, rms_i = float(np.max(np.abs(volts))), math.sqrt(mean_sq)
    used.append(peak_v / p["v_max"])
    if sheet.nominal_current is not None:
        used.append(rms_i / sheet.nominal_current)
    spare = 1.0 - max(used)
    return Option(name, r, label, peak_v, float(np.sqrt(np.mean(volts**2))),
                  float(np.max(np.abs(current))), rms_i, temperature, spare,
                  bool(spare >= margin))  # fmt: skip


def size(exp: Experiment, margin: float = 0.2, motors: Sequence[str] | None = None) -> list[Option]:
    """The chosen option of every joint (see the module's docstring).

    Raises:
        ConfigError: If some joint has no feasible motor and gear (naming the joint and the
            best option's spare).
    """
    names = list(motors) if motors is not None else catalogue()
    sheets = {n: load_datasheet(n) for n in names}
    order = sorted(names, key=lambda n: float(sheets[n].model()["Km"] * sheets[n].model()["v_max"]
                                               / sheets[n].model()["R"]))  # fmt: skip
    d = demand(exp)
    chosen = []
    for j, joint in enumerate(exp.robot.joints):
        best: Option | None = None
        pick: Option | None = None
        for name in order:
            options = [evaluate(name, sheets[name], r, label, d, j, margin)
                       for r, label in gears(joint.kind == "prismatic")]  # fmt: skip
            top = max(options, key=lambda o: o.spare)
            best = top if best is None or top.spare > best.spare else best
            feasible = [o for o in options if o.feasible]
            if feasible:  # the least reduction: the least reflected inertia, the most speed
                pick = max(feasible, key=lambda o: o.r)
                break
        if pick is None:
            assert best is not None
            raise ConfigError(
                f"voltarm size: no motor of the catalogue drives joint {joint.name!r} on this "
                f"path with {100 * margin:g} % to spare; the best, {best.motor} at {best.gear}, "
                f"leaves {100 * best.spare:.0f} %"
            )
        chosen.append(pick)
    return chosen


def table(exp: Experiment, options: Sequence[Option], margin: float) -> str:
    """The sizing table, one row per joint."""
    head = (f"{'joint':<24}{'motor':<18}{'gear':<18}{'peak V':>8}{'RMS V':>8}{'peak A':>8}"
            f"{'RMS A':>8}{'T [°C]':>8}{'spare':>7}")  # fmt: skip
    rows = [head]
    for joint, o in zip(exp.robot.joint_names, options, strict=True):
        rows.append(f"{joint:<24}{o.motor:<18}{o.gear:<18}{o.peak_v:8.2f}{o.rms_v:8.2f}"
                    f"{o.peak_i:8.2f}{o.rms_i:8.2f}{o.temperature:8.1f}"
                    f"{100 * o.spare:6.0f}%")  # fmt: skip
    rows.append(f"(spare: the smallest share left of the nominal voltage, the continuous current "
                f"and the temperature rise to the winding's limit at {AMBIENT:g} °C; at least "
                f"{100 * margin:g} %)")  # fmt: skip
    return "\n".join(rows)


def motor_table(exp: Experiment, options: Sequence[Option]) -> str:
    """A motor table file (``motors: FILE`` of an experiment) of the chosen motors and gears."""
    params = {o.motor: load_datasheet(o.motor).model() for o in options}
    lines = ["# Written by voltarm size: one motor per joint, "
             + ", ".join(f"{j}: {o.motor} at {o.gear}"
                         for j, o in zip(exp.robot.joint_names, options, strict=True))]  # fmt: skip
    for key in ("R", "L", "Kb", "Km", "J", "B", "v_max"):
        lines.append(f"{key}: [{', '.join(f'{params[o.motor][key]:.9g}' for o in options)}]")
    lines.append(f"r: [{', '.join(f'{o.r:.9g}' for o in options)}]")
    return "\n".join(lines) + "\n"
