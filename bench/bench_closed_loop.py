"""Closed-loop speed of voltarm, side by side with MuJoCo's ``dcmotor`` actuator as the plant.

For the SCARA of Simulation 1 (12 s at T = 1 ms, RK4 with 4 substeps) and the 7-joint Panda
(configs/panda_circle.yaml), prints:

- the plant alone: microseconds per control period (``arm.step``) and per ``arm.derivative``;
- the controller alone: microseconds per tick;
- the whole closed loop as ``voltarm run`` does it (no figures, no playback): wall time and
  real-time factor;
- the same loop with MuJoCo's dcmotor arm as the plant (an MJCF written from the same model and
  motor table, RK4 at the same step), driven by voltarm's controller through voltarm's loop:
  wall time, and the ratio voltarm / MuJoCo, alternating, several repetitions, medians;
- the agreement of the two plants on a 2 s open-loop voltage run (max joint difference);
- peak memory of the process.

    pip install -e ".[bench]" && python bench/bench_closed_loop.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from mujoco_plant import MujocoArm
from voltarm.config import load_config
from voltarm.experiment import Experiment
from voltarm.sim import simulate

ROOT = Path(__file__).resolve().parents[1]


def _us(fn: object, number: int, repeat: int = 5) -> float:
    return statistics.median(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6  # type: ignore[arg-type]


def _loop(exp: Experiment, plant: object) -> float:
    cfg = exp.loaded.config
    start = time.perf_counter()
    simulate(
        plant,  # type: ignore[arg-type]
        exp.controller, exp.trajectory, exp.disturbances, duration=cfg.duration,
        sampling_period=cfg.sampling_period, substeps=exp.substeps, x0=exp.x0,
        check_joint_limits=cfg.monitor.joint_limits,
        singular_value_min=cfg.monitor.singular_value_min,
    )  # fmt: skip
    return time.perf_counter() - start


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
    rows = [
        ("plant   arm.derivative", _us(lambda: arm.derivative(x, v, phi), 5000)),
        ("plant   arm.step (1 period)", _us(lambda: arm.step(x, v, phi, T, sub), 2000)),
        (f"plant   MuJoCo mj_step x {sub} (1 period)",
         _us(lambda: mj.advance(x, v, phi, T, sub, False), 2000)),
        ("control controller.step (1 tick)",
         _us(lambda: ctrl.step(0.001, q, qd, xd, vd, ad), 2000)),
    ]  # fmt: skip
    for label, us in rows:
        print(f"  {label:<38}{us:9.2f} us")
    times: dict[str, list[float]] = {"voltarm": [], "mujoco": []}
    for _ in range(repeat):  # alternate, same process
        times["voltarm"].append(_loop(exp, arm))
        times["mujoco"].append(_loop(exp, MujocoArm(exp.robot, exp.motors, T, sub)))
    tv, tm = statistics.median(times["voltarm"]), statistics.median(times["mujoco"])
    print(f"  loop    voltarm plant: {tv:7.3f} s  ({cfg.duration / tv:5.1f} x real time)"
          f"   [{', '.join(f'{t:.3f}' for t in times['voltarm'])}]")  # fmt: skip
    print(f"  loop    MuJoCo plant:  {tm:7.3f} s  ({cfg.duration / tm:5.1f} x real time)"
          f"   [{', '.join(f'{t:.3f}' for t in times['mujoco'])}]")  # fmt: skip
    print(f"  ratio   voltarm / MuJoCo = {tv / tm:.2f} (median of {repeat})")
    print(f"  agree   derivative (qdd, dI/dt) at 50 random states: max rel. diff "
          f"{_acceleration_agreement(exp, mj):.2e}")  # fmt: skip
    print(f"  agree   open loop, 2 s: max |q_voltarm - q_mujoco| = {_agreement(exp, mj):.2e} rad")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}")
    for config in ("scara_sim1.yaml", "panda_circle.yaml"):
        bench(config, args.repeat)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak memory (max RSS) {peak:.0f} MB")


if __name__ == "__main__":
    main()
