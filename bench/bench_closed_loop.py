"""Closed-loop speed of voltarm, side by side with MuJoCo's ``dcmotor`` actuator as the plant.

For the SCARA of Simulation 1 (12 s at T = 1 ms, RK4 with 4 substeps) and the 7-joint Panda
(configs/panda_circle.yaml), prints:

- the plant alone: microseconds per control period (``arm.integrate`` from Python, and the RK4
  kernel inside compiled code) and per ``arm.derivative``; MuJoCo's ``mj_step`` x substeps from
  Python and inside its C loop (``nstep``);
- the controller alone: microseconds per tick, from Python and inside compiled code;
- the whole closed loop as ``voltarm run`` does it (the compiled loop; no figures, no playback):
  wall time and real-time factor; and the same voltarm plant and controller through the Python
  loop, for comparison;
- the same loop with MuJoCo's dcmotor arm as the plant (an MJCF written from the same model and
  motor table, RK4 at the same step), driven by voltarm's controller through voltarm's loop
  (MuJoCo has no compiled model for voltarm's compiled loop, so this is the Python loop):
  wall time, and the ratios, alternating, several repetitions, medians; and MuJoCo's floor, the
  C time of its plant plus the compiled controller tick, which no loop around MuJoCo can beat;
- the agreement of the two plants on a 2 s open-loop voltage run (max joint difference);
- peak memory of the process;
- every shipped configuration (``configs/*.yaml``, each scenario x variant of
  ``configs/compare_scara.yaml`` with its common uncertainty, not the sweep): which loop it takes,
  wall time of ``Experiment.run`` over its full duration and the real-time factor (median of
  ``--repeat``), after one warm-up run; ``--shipped`` prints only this table (it uses public
  APIs only, so the same script measures an older checkout: ``PYTHONPATH=old/src``).

- Simulation 1 with each motor feature of docs/model.md on (heating, drive limits, both), and
  the ratio to all off (``--motors`` prints only this table).

    pip install -e ".[bench]" && python bench/bench_closed_loop.py [--repeat 5] [--shipped|--motors]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import sys
import time
import timeit
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from numba import njit

from mujoco_plant import MujocoArm
from voltarm.config import load_config
from voltarm.experiment import Experiment
from voltarm.kernels.plant import rk4_into
from voltarm.kernels.rigid_body import workspace
from voltarm.sim import simulate

ROOT = Path(__file__).resolve().parents[1]


def _us(fn: object, number: int, repeat: int = 5) -> float:
    return statistics.median(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6  # type: ignore[arg-type]


def _loop(exp: Experiment, plant: object, compiled: bool = True) -> float:
    cfg = exp.loaded.config
    start = time.perf_counter()
    res = simulate(
        plant,  # type: ignore[arg-type]
        exp.controller, exp.trajectory, exp.disturbances, duration=cfg.duration,
        sampling_period=cfg.sampling_period, substeps=exp.substeps, x0=exp.x0,
        check_joint_limits=cfg.monitor.joint_limits,
        singular_value_min=cfg.monitor.singular_value_min, compiled=compiled,
    )  # fmt: skip
    wall = time.perf_counter() - start
    assert res.meta["loop"] == ("compiled" if compiled and plant is exp.arm else "python")
    return wall


@njit
def _rk4_periods(x: np.ndarray, u: np.ndarray, h: float, sub: int, tree: Any, circuit: Any,
                 count: int) -> float:  # fmt: skip
    ws = workspace(u.shape[0])
    y = x.copy()
    for _ in range(count):
        y[:] = x
        rk4_into(y, u, h, sub, tree, circuit, ws)
    return y[0]


def _tick_loop() -> Any:
    """A compiled loop of controller ticks alone (built on first use: ``--shipped`` needs no
    :mod:`voltarm.kernels.dispatch`, so the script also measures older checkouts)."""
    try:
        from voltarm.kernels.dispatch import controller_tick
    except ImportError:  # before issue 19 the dispatch was in kernels/laws.py
        from voltarm.kernels.laws import controller_tick  # type: ignore[import-not-found,no-redef]

    @njit
    def ticks(x: np.ndarray, path: Any, kernel: Any, count: int) -> None:
        for k in range(count):
            controller_tick(k, x, path[0], path[1], path[2], kernel.tree, kernel.params,
                            kernel.state, kernel.log)  # fmt: skip

    return ticks


def _compiled_costs(exp: Experiment, x: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """Microseconds per RK4 period and per controller tick, inside compiled code."""
    cfg = exp.loaded.config
    T, sub = cfg.sampling_period, exp.substeps
    tree, circuit = exp.arm.kernel_model  # type: ignore[misc]
    count = 2000
    _rk4_periods(x, v, T / sub, sub, tree, circuit, 2)
    start = time.perf_counter()
    _rk4_periods(x, v, T / sub, sub, tree, circuit, count)
    plant = (time.perf_counter() - start) / count * 1e6
    ctrl = exp.controller
    ctrl.reset()
    t = np.arange(count) * T
    path = tuple(np.ascontiguousarray(a) for a in exp.trajectory.evaluate(t))
    names = ("v_cmd", "X", "e", "ed", "edd", "s", "f", "ybar", "sigma_min")
    log1 = ctrl._new_log(count)  # type: ignore[attr-defined]
    kernel = ctrl.compiled_tick(dict(zip(names, log1, strict=True)))
    assert kernel is not None
    _ticks = _tick_loop()
    _ticks(x, path, kernel, 2)
    ctrl.reset()
    start = time.perf_counter()
    _ticks(x, path, kernel, count)
    tick = (time.perf_counter() - start) / count * 1e6
    ctrl.reset()
    return plant, tick


def _mujoco_c_period(mj: MujocoArm, x: np.ndarray, v: np.ndarray, sub: int) -> float:
    """Microseconds per period of ``mj_step`` inside MuJoCo's own C loop (``nstep``)."""
    import mujoco

    mj.check_state(x)
    mj.data.ctrl[:] = v
    periods = 2000
    start = time.perf_counter()
    mujoco.mj_step(mj.model, mj.data, periods * sub)
    return (time.perf_counter() - start) / periods * 1e6


def _acceleration_agreement(exp: Experiment, mj: MujocoArm) -> float:
    """Max relative difference of qdd and dI/dt at 50 random states and voltages."""
    import mujoco

    arm, n = exp.arm, exp.arm.n
    rng = np.random.default_rng(1)
    lo, hi = np.maximum(exp.robot.lower_limits, -2.5), np.minimum(exp.robot.upper_limits, 2.5)
    worst = 0.0
    for _ in range(50):
        x = np.concatenate([rng.uniform(lo, hi), rng.normal(size=n), rng.normal(size=n)])
        v = rng.uniform(-10, 10, n)
        mj.check_state(x)
        mj.data.ctrl[:] = v
        mujoco.mj_forward(mj.model, mj.data)
        ours = arm.derivative(x, v, np.zeros(n))
        theirs = np.concatenate([mj.data.qacc, mj.data.act_dot])
        worst = max(worst, float(np.max(np.abs(ours[n:] - theirs) / (1 + np.abs(theirs)))))
    return worst


def _agreement(exp: Experiment, mj: MujocoArm) -> float:
    arm = exp.arm
    n = arm.n
    T = exp.loaded.config.sampling_period
    xa = exp.x0.copy()
    xm = mj.check_state(exp.x0.copy())
    rng = np.random.default_rng(0)
    freq = rng.uniform(1.0, 5.0, n)
    amp = np.minimum(np.asarray(arm.motors.v_max) * 0.3, 12.0)
    worst = 0.0
    zeros = np.zeros(n)
    for k in range(round(2.0 / T)):
        v = amp * np.sin(freq * k * T)
        xa, _ = arm.advance(xa, v, zeros, T, exp.substeps, False)
        xm, _ = mj.advance(xm, v, zeros, T, exp.substeps, False)
        worst = max(worst, float(np.max(np.abs(xa[:n] - xm[:n]))))
    return worst


def bench(config: str, repeat: int) -> None:
    exp = Experiment.build(load_config(ROOT / "configs" / config))
    cfg = exp.loaded.config
    T, sub = cfg.sampling_period, exp.substeps
    arm, ctrl = exp.arm, exp.controller
    n = arm.n
    x = exp.x0.copy()
    v = np.full(n, 2.0)
    phi = np.zeros(n)
    exp.run()  # warm-up: numba kernels compiled or loaded from cache
    mj = MujocoArm(exp.robot, exp.motors, T, sub)
    xd, vd, ad = exp.trajectory(0.0)
    q, qd = x[:n].copy(), x[n : 2 * n].copy()
    ctrl.reset()
    print(f"\n== {config}: {exp.robot.name}, {n} joints, {cfg.duration:g} s at T = {T:g} s, "
          f"RK4 x {sub} ({exp.ticks} ticks)")  # fmt: skip
    mj.check_state(x)
    rk4_us, tick_us = _compiled_costs(exp, x, v)
    mj_c_us = _mujoco_c_period(mj, x, v, sub)
    rows = [
        ("plant   arm.derivative (from Python)", _us(lambda: arm.derivative(x, v, phi), 5000)),
        ("plant   arm.integrate, 1 period (from Python)",
         _us(lambda: arm.integrate(x, v, phi, T, sub), 2000)),
        ("plant   RK4 period inside compiled code", rk4_us),
        (f"plant   MuJoCo mj_step x {sub} (from Python)",
         _us(lambda: mj.advance(x, v, phi, T, sub, False), 2000)),
        (f"plant   MuJoCo mj_step x {sub} (in its C loop)", mj_c_us),
        ("control controller.step (from Python)",
         _us(lambda: ctrl.step(0.001, q, qd, xd, vd, ad), 2000)),
        ("control tick inside compiled code", tick_us),
    ]  # fmt: skip
    for label, us in rows:
        print(f"  {label:<44}{us:9.2f} us")
    times: dict[str, list[float]] = {"compiled": [], "python": [], "mujoco": []}
    mujoco_loop = True
    for _ in range(repeat):  # alternate, same process
        times["compiled"].append(_loop(exp, arm))
        times["python"].append(_loop(exp, arm, compiled=False))
        if mujoco_loop:
            try:
                times["mujoco"].append(_loop(exp, MujocoArm(exp.robot, exp.motors, T, sub)))
            except AttributeError as exc:  # simulate wants what the MuJoCo plant lacks
                print(f"  (MuJoCo plant not runnable through simulate: {exc})")
                mujoco_loop = False
                del times["mujoco"]
    med = {name: statistics.median(values) for name, values in times.items()}
    labels = {
        "compiled": "voltarm, compiled loop (voltarm run)",
        "python": "voltarm plant, Python loop",
        "mujoco": "MuJoCo plant, Python loop",
    }
    for name, label in labels.items():
        if name not in med:
            continue
        print(f"  loop    {label:<37}{med[name]:7.3f} s  ({cfg.duration / med[name]:5.1f} x real "
              f"time)   [{', '.join(f'{t:.3f}' for t in times[name])}]")  # fmt: skip
    floor = exp.ticks * (mj_c_us + tick_us) * 1e-6
    print(f"  floor   MuJoCo C plant + compiled tick, no loop: {floor:7.3f} s")
    if "mujoco" in med:
        print(
            f"  ratio   voltarm run / MuJoCo-plant loop = {med['compiled'] / med['mujoco']:.2f}; "
            f"same Python loop: {med['python'] / med['mujoco']:.2f}; "
            f"voltarm run / MuJoCo floor: {med['compiled'] / floor:.2f} (medians of {repeat})"
        )
    print(f"  agree   derivative (qdd, dI/dt) at 50 random states: max rel. diff "
          f"{_acceleration_agreement(exp, mj):.2e}")  # fmt: skip
    print(f"  agree   open loop, 2 s: max |q_voltarm - q_mujoco| = {_agreement(exp, mj):.2e} rad")


def shipped_cases() -> list[tuple[str, str, dict[str, Any]]]:
    """``(label, config file, updates)`` of every shipped configuration and study variant."""
    from voltarm.study import CompareSpec, read_spec

    configs = ROOT / "configs"
    cases: list[tuple[str, str, dict[str, Any]]] = [
        (p.stem, p.name, {}) for p in sorted(configs.glob("*.yaml"))
        if not p.stem.startswith(("compare_", "sweep_"))  # the study specs
    ]  # fmt: skip
    spec: CompareSpec = read_spec(configs / "compare_scara.yaml", CompareSpec)
    for scen_name, scen in spec.scenarios.items():
        for var_name, updates in spec.variants.items():
            merged = {**spec.common, **scen.set, **updates}
            cases.append((f"compare {scen_name}/{var_name}", scen.config, merged))
    return cases


def shipped(repeat: int) -> None:
    """The loop, wall time and real-time factor of every shipped configuration."""
    print(f"\n== every shipped configuration: Experiment.run, median of {repeat} after a warm-up")
    print(f"  {'configuration':<36}{'loop':<10}{'sim [s]':>8}{'wall [s]':>10}{'x real time':>13}")
    for label, config, updates in shipped_cases():
        exp = Experiment.build(load_config(ROOT / "configs" / config, updates=updates))
        loop = exp.run().meta["loop"]  # warm-up: kernels compiled or loaded
        walls = []
        for _ in range(repeat):
            start = time.perf_counter()
            exp.run()
            walls.append(time.perf_counter() - start)
        wall = statistics.median(walls)
        dur = exp.loaded.config.duration
        print(f"  {label:<36}{loop:<10}{dur:8.1f}{wall:10.3f}{dur / wall:13.1f}", flush=True)


#: The motor features of docs/model.md, each on Simulation 1 (``--motors``).
MOTOR_FEATURES: dict[str, list[str]] = {
    "off": [],
    "thermal": ["motors.thermal={resistance: 10.0, timeconst: 30.0}"],
    "saturation": ["motors.saturation={torque: 0.5, current: 3.0, current_rate: 2e4}"],
    "both": [
        "motors.thermal={resistance: 10.0, timeconst: 30.0}",
        "motors.saturation={torque: 0.5, current: 3.0, current_rate: 2e4}",
    ],
    "cogging": ["motors.cogging={amplitude: 0.05, poles: 6, phase: 0.3}"],
    "lugre": [
        "motors.lugre={stiffness: 1000.0, damping: 0.5, coulomb: 0.005, static: 0.008, "
        "stribeck: 1.0}"
    ],
}


def motor_features(repeat: int) -> None:
    """Simulation 1's wall time with each motor feature (heating, drive limits, cogging, LuGre)
    on."""
    print(f"\n== Simulation 1 with the motor features: Experiment.run, median of {repeat}")
    print(f"  {'features':<14}{'loop':<10}{'wall [s]':>10}{'vs off':>9}")
    base = None
    for label, overrides in MOTOR_FEATURES.items():
        exp = Experiment.build(load_config(ROOT / "configs" / "scara_sim1.yaml", overrides))
        loop = exp.run().meta["loop"]  # warm-up
        walls = []
        for _ in range(repeat):
            start = time.perf_counter()
            exp.run()
            walls.append(time.perf_counter() - start)
        wall = statistics.median(walls)
        base = wall if base is None else base
        print(f"  {label:<14}{loop:<10}{wall:10.3f}{wall / base:9.2f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--shipped", action="store_true", help="only the shipped-config table")
    parser.add_argument("--motors", action="store_true", help="only the motor-feature table")
    args = parser.parse_args()
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}")
    if args.motors:
        motor_features(args.repeat)
        return
    if not args.shipped:
        for config in ("scara_sim1.yaml", "panda_circle.yaml"):
            bench(config, args.repeat)
    shipped(max(1, min(args.repeat, 3)))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak memory (max RSS) {peak:.0f} MB")


if __name__ == "__main__":
    main()
