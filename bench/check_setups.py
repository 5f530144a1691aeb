"""The seeded setups of ``bench/check_vs_run.py``: experiment configs drawn from the shipped ones.

A setup is drawn by :func:`draw_setup` from ``numpy.random.default_rng([seed, index])`` (so
setup ``i`` of a seed is the same whatever ``--n``) as a plain JSON-ready mapping of choices;
:func:`config_for` turns it into an experiment config (a mapping to write as YAML). What varies:

- the arm: the shipped ``scara_sim1``, ``ur5_circle`` and ``panda_circle``, or ``any_arm`` with
  the robot line set to an arm of ``voltarm robots``;
- the motors: the config's own table (the SCARA's ``motors.yaml``, or the default motors with
  gears sized from the URDF's effort limits), or a catalogue-like table of one of three classes
  (12 V coreless motors with L/R of 20-60 us behind 1:100, 24 V brushed motors, 48 V servos
  behind 1:120 to 1:160), the same on every joint or the larger class on the proximal half of
  the joints;
- the gains: ``auto`` or manual (the SCARA's own, the paper's; elsewhere the paper's kp, kd with
  alpha 0.05 or 0.285);
- the sensor: a delay of 0-3 ticks, noise on q and qd, an encoder's quantisation;
- a payload the controller does not know;
- a start off the path (placed by the worker, which needs the built experiment:
  ``start_offset_m`` and ``start_direction`` here);
- the task (position, or pose on arms of 6 joints or more) and the path (a relative circle,
  line or waypoints, sized to the arm); the integrator (the config's pinned substeps or auto).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"

#: Arms of ``voltarm robots`` used with ``any_arm.yaml``: name -> (active joints, size class,
#: the task axes a position task tracks).
ARMS: dict[str, tuple[int, str, str]] = {
    "so100": (6, "small", "xyz"),
    "so101": (5, "small", "xyz"),
    "finger_edu": (3, "small", "xyz"),
    "asr_twodof": (2, "small", "xy"),  # planar, joints about z
    "ur3": (6, "medium", "xyz"),
    "z1": (6, "medium", "xyz"),
    "kinova": (6, "medium", "xyz"),
    "xarm7": (7, "medium", "xyz"),
    "panda": (7, "medium", "xyz"),
    "ur5": (6, "large", "xyz"),
    "ur10": (6, "large", "xyz"),
    "baxter_left": (7, "large", "xyz"),
    "talos_left_arm": (6, "large", "xyz"),
    "tiago": (7, "large", "xyz"),
    "pr2_left": (7, "large", "xyz"),
}
#: The shipped bases: name -> (joints, size class, weight of the draw).
BASES: dict[str, tuple[int, str, float]] = {
    "scara_sim1": (3, "medium", 0.2),
    "ur5_circle": (6, "large", 0.15),
    "panda_circle": (7, "medium", 0.15),
    "any_arm": (0, "", 0.5),
}
#: Motor classes: name -> ranges (low, high), drawn log-uniformly; ``tau_e`` is L/R [s].
MOTOR_CLASSES: dict[str, dict[str, tuple[float, float]]] = {
    "coreless12": {"v_max": (12, 12), "R": (5.0, 12.0), "tau_e": (20e-6, 60e-6),
                   "Km": (0.01, 0.03), "J": (5e-7, 3e-6), "B": (1e-6, 1e-5),
                   "gear": (100, 100)},
    "brushed24": {"v_max": (24, 24), "R": (1.0, 4.0), "tau_e": (0.2e-3, 1.0e-3),
                  "Km": (0.03, 0.08), "J": (5e-6, 3e-5), "B": (1e-5, 1e-4),
                  "gear": (100, 130)},
    "servo48": {"v_max": (48, 48), "R": (0.3, 1.5), "tau_e": (0.5e-3, 3.0e-3),
                "Km": (0.08, 0.2), "J": (2e-5, 1.5e-4), "B": (1e-4, 1e-3),
                "gear": (120, 160)},
}  # fmt: skip
#: Which motor classes an arm of a size class draws from, with their weights.
CLASS_CHOICE: dict[str, dict[str, float]] = {
    "small": {"coreless12": 0.6, "brushed24": 0.4},
    "medium": {"coreless12": 0.15, "brushed24": 0.45, "servo48": 0.4},
    "large": {"brushed24": 0.3, "servo48": 0.7},
}
#: Per size class: payload [kg] high end, path size [m] (low, high).
PAYLOAD_MAX = {"small": 0.2, "medium": 1.5, "large": 3.0}
PATH_SIZE = {"small": (0.02, 0.05), "medium": (0.03, 0.1), "large": (0.05, 0.15)}
ENCODER_COUNTS = (4096, 16384, 65536, 262144)


def _pick(rng: np.random.Generator, weights: dict[str, float]) -> str:
    names = list(weights)
    p = np.array([weights[k] for k in names], dtype=float)
    return str(names[int(rng.choice(len(names), p=p / p.sum()))])


def _log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    return float(math.exp(rng.uniform(math.log(low), math.log(high))))


def draw_motor(rng: np.random.Generator, cls: str) -> dict[str, float]:
    """One catalogue-like motor of class ``cls``: R [ohm], L [H], Km = Kb, J, B, r, v_max."""
    c = MOTOR_CLASSES[cls]
    R = _log_uniform(rng, *c["R"])
    km = _log_uniform(rng, *c["Km"])
    gear = round(rng.uniform(*c["gear"]) / 10) * 10
    return {
        "R": round(R, 4), "L": float(f"{R * _log_uniform(rng, *c['tau_e']):.4g}"),
        "Kb": round(km, 5), "Km": round(km, 5),
        "J": float(f"{_log_uniform(rng, *c['J']):.3g}"),
        "B": float(f"{_log_uniform(rng, *c['B']):.3g}"),
        "r": float(f"{1.0 / gear:.6g}"), "v_max": float(c["v_max"][0]),
    }  # fmt: skip


def _draw_motors(rng: np.random.Generator, size: str, dof: int) -> dict[str, Any]:
    """The motor choice: the config's own, one class on every joint, or two classes (the
    larger on the proximal half of the joints)."""
    u = rng.uniform()
    if u < 0.3:
        return {"kind": "config"}
    cls = _pick(rng, CLASS_CHOICE[size])
    if u < 0.8 or dof < 4:
        return {"kind": "uniform", "classes": [cls], "table": [draw_motor(rng, cls)]}
    order = list(MOTOR_CLASSES)
    small = order[max(0, order.index(cls) - 1)]
    tables = [draw_motor(rng, cls), draw_motor(rng, small)]
    return {"kind": "mixed", "classes": [cls, small], "table": tables, "split": dof // 2}


def _draw_sensor(rng: np.random.Generator, prismatic: bool) -> dict[str, Any]:
    counts = None
    if rng.uniform() < 0.4:
        counts = int(rng.choice(ENCODER_COUNTS[2:] if prismatic else ENCODER_COUNTS))
    return {
        "delay_ticks": int(rng.integers(0, 4)),
        "noise_q": float(f"{_log_uniform(rng, 1e-6, 1e-4):.2g}") if rng.uniform() < 0.35 else 0.0,
        "noise_qd": float(f"{_log_uniform(rng, 1e-4, 1e-2):.2g}") if rng.uniform() < 0.3 else 0.0,
        "encoder_counts": counts,
    }


def _draw_path(rng: np.random.Generator, size: str, axes: str, duration: float) -> dict[str, Any]:
    """A relative path sized to the arm: a circle (70 %), a line or waypoints."""
    low, high = PATH_SIZE[size]
    scale = float(f"{rng.uniform(low, high):.3g}")
    planes = ["xy"] if axes == "xy" else ["xy", "yz", "zx"]
    u = rng.uniform()
    if u < 0.7:
        return {"type": "circle", "radius": scale, "plane": str(rng.choice(planes)),
                "period": float(f"{rng.uniform(3.0, 8.0):.2g}"),
                "phase_deg": float(round(rng.uniform(0, 360))),
                "direction": int(rng.choice([1, -1]))}  # fmt: skip
    d = rng.normal(size=3)
    if axes == "xy":
        d[2] = 0.0
    d = d / np.linalg.norm(d)
    if u < 0.85:
        move = min(float(f"{rng.uniform(0.8, 2.5):.2g}"), duration / 2)
        return {"type": "line", "end": (2 * scale * d).round(4).tolist(), "duration": move}
    pts = [[0.0, 0.0, 0.0]]
    for _ in range(3):
        step = rng.normal(size=3)
        if axes == "xy":
            step[2] = 0.0
        pts.append((np.asarray(pts[-1]) + scale * step / np.linalg.norm(step)).round(4).tolist())
    times = np.linspace(0.0, duration * rng.uniform(0.6, 0.9), len(pts)).round(3).tolist()
    return {"type": "waypoints", "points": pts, "times": times}


def draw_setup(seed: int, index: int, duration: float) -> dict[str, Any]:
    """Setup ``index`` of ``seed``: the choices, JSON-ready (see the module's docstring)."""
    rng = np.random.default_rng([seed, index])
    base = _pick(rng, {k: v[2] for k, v in BASES.items()})
    if base == "any_arm":
        arm = str(rng.choice(list(ARMS)))
        dof, size, axes = ARMS[arm]
    else:
        arm = {"scara_sim1": "scara", "ur5_circle": "ur5", "panda_circle": "panda"}[base]
        dof, size, _ = BASES[base]
        axes = "xyz"
    task = "pose" if dof >= 6 and rng.uniform() < 0.3 else "position"
    paper_gains = {"kp": 388.0, "kd": 108.0, "alpha": float(rng.choice([0.05, 0.285]))}
    gains = "auto" if rng.uniform() < (0.5 if base == "scara_sim1" else 0.8) else "manual"
    keep_path = base == "scara_sim1" and rng.uniform() < 0.5
    off = rng.uniform() < 0.3
    direction = rng.normal(size=3)
    if axes == "xy":
        direction[2] = 0.0
    return {
        "index": index, "seed": seed, "base": base, "arm": arm, "joints": dof, "size": size,
        "task": task, "axes": axes,
        "motors": _draw_motors(rng, size, dof),
        "gains": gains, "manual_gains": None if base == "scara_sim1" else paper_gains,
        "sensor": _draw_sensor(rng, base == "scara_sim1"),
        "payload_kg": float(f"{rng.uniform(0.1, 1) * PAYLOAD_MAX[size]:.2g}")
        if rng.uniform() < 0.35 else 0.0,
        "start_offset_m": float(f"{rng.uniform(0.005, 0.03):.2g}") if off else 0.0,
        "start_direction": (direction / np.linalg.norm(direction)).round(4).tolist(),
        "path": None if keep_path else _draw_path(rng, size, axes, duration),
        "keep_substeps": bool(rng.uniform() < 0.3),
        "config_seed": int(rng.integers(0, 2**31)),
    }  # fmt: skip


def _motor_section(spec: dict[str, Any], base_cfg: dict[str, Any]) -> Any:
    m = spec["motors"]
    if m["kind"] == "config":
        motors = base_cfg.get("motors")
        return None if motors is None else str((CONFIGS / motors).resolve())
    if m["kind"] == "uniform":
        return dict(m["table"][0])
    n, k = spec["joints"], m["split"]
    big, small = m["table"]
    return {p: [big[p]] * k + [small[p]] * (n - k) for p in big}


def _controller(spec: dict[str, Any], base_cfg: dict[str, Any]) -> dict[str, Any]:
    ctrl = dict(base_cfg["controller"])
    if spec["task"] == "pose":  # let the controller pick the premise and the inverse
        for key in ("premise", "inverse", "damping"):
            ctrl.pop(key, None)
    if spec["gains"] == "auto":
        for key in ("kp", "kd", "alpha", "membership"):
            ctrl.pop(key, None)
        ctrl["gains"] = "auto"
    elif spec["manual_gains"] is not None:
        ctrl["gains"] = "manual"
        ctrl.update(spec["manual_gains"])
    return ctrl


def _trajectory(spec: dict[str, Any], base_cfg: dict[str, Any]) -> dict[str, Any]:
    p = spec["path"]
    if p is None:
        return dict(base_cfg["trajectory"])
    origin = [0.0, 0.0, 0.0]
    if p["type"] == "circle":
        return {"type": "circle", "relative": True, "center": origin, "radius": p["radius"],
                "period": p["period"], "plane": p["plane"], "phase_deg": p["phase_deg"],
                "direction": p["direction"]}  # fmt: skip
    if p["type"] == "line":
        return {"type": "line", "relative": True, "start": origin, "end": p["end"],
                "duration": p["duration"]}  # fmt: skip
    return {"type": "waypoints", "relative": True, "points": p["points"], "times": p["times"]}


def config_for(spec: dict[str, Any], duration: float) -> dict[str, Any]:
    """The experiment config of a setup (with the start on the path: the worker moves it)."""
    base_cfg = yaml.safe_load((CONFIGS / f"{spec['base']}.yaml").read_text())
    cfg: dict[str, Any] = {"name": f"setup{spec['index']:03d}",
                           "description": describe(spec), "seed": spec["config_seed"]}  # fmt: skip
    robot = dict(base_cfg["robot"])
    if spec["base"] == "any_arm":
        robot = {"name": spec["arm"]}
    if "urdf" in robot:
        robot["urdf"] = str((CONFIGS / robot["urdf"]).resolve())
    cfg["robot"] = robot
    motors = _motor_section(spec, base_cfg)
    if motors is not None:
        cfg["motors"] = motors
    task: dict[str, Any] = {"type": spec["task"]}
    if spec["task"] == "position" and spec["axes"] != "xyz":
        task["axes"] = spec["axes"]
    if spec["base"] != "scara_sim1" or spec["task"] != "position":
        cfg["task"] = task
    cfg["controller"] = _controller(spec, base_cfg)
    cfg["trajectory"] = _trajectory(spec, base_cfg)
    s = spec["sensor"]
    sensor = {"delay_ticks": s["delay_ticks"], "noise_q": s["noise_q"], "noise_qd": s["noise_qd"],
              "quantization": 0.0 if s["encoder_counts"] is None
              else float(f"{2 * math.pi / s['encoder_counts']:.6g}")}  # fmt: skip
    cfg["uncertainty"] = {"payload_mass": spec["payload_kg"], "sensor": sensor}
    cfg["duration"] = duration
    cfg["sampling_period"] = base_cfg["sampling_period"]
    keep = spec["keep_substeps"] or spec["motors"]["kind"] == "config"
    if keep and "integration" in base_cfg:
        cfg["integration"] = dict(base_cfg["integration"])
    cfg["outputs"] = {"figures": False, "playback": False}
    return cfg


def _motor_text(spec: dict[str, Any]) -> str:
    m = spec["motors"]
    if m["kind"] == "config":
        return "the config's motors"
    parts = []
    for cls, t in zip(m["classes"], m["table"], strict=True):
        tau_us = t["L"] / t["R"] * 1e6
        parts.append(f"{cls} (R {t['R']:g} ohm, L/R {tau_us:.0f} us, Km {t['Km']:g}, "
                     f"J {t['J']:g}, 1:{1 / t['r']:.0f}, {t['v_max']:g} V)")  # fmt: skip
    if m["kind"] == "mixed":
        return f"{parts[0]} on joints 1-{m['split']}, {parts[1]} on the rest"
    return parts[0]


def describe(spec: dict[str, Any]) -> str:
    """One line: what this setup is."""
    s = spec["sensor"]
    sensor = [f"delay {s['delay_ticks']}"]
    if s["noise_q"]:
        sensor.append(f"noise_q {s['noise_q']:g}")
    if s["noise_qd"]:
        sensor.append(f"noise_qd {s['noise_qd']:g}")
    if s["encoder_counts"]:
        sensor.append(f"{s['encoder_counts']}-count encoder")
    p = spec["path"]
    if p is None:
        path = "the config's path"
    elif p["type"] == "circle":
        path = f"circle r {p['radius']:g} m, {p['period']:g} s, {p['plane']}"
    elif p["type"] == "line":
        path = f"line {np.linalg.norm(p['end']):.3g} m in {p['duration']:g} s"
    else:
        path = f"waypoints x{len(p['points'])}"
    gains = spec["gains"]
    if gains == "manual":
        g = spec["manual_gains"]
        gains = "manual (the config's)" if g is None else f"manual kp 388 kd 108 alpha {g['alpha']}"
    return "; ".join([
        f"{spec['arm']} ({spec['base']}, {spec['joints']} joints), {spec['task']} task",
        _motor_text(spec), f"gains {gains}", "sensor " + ", ".join(sensor),
        f"payload {spec['payload_kg']:g} kg",
        f"start {spec['start_offset_m'] * 1e3:g} mm off the path" if spec["start_offset_m"]
        else "start on the path",
        path,
    ])  # fmt: skip
