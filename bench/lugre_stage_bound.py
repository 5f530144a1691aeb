"""Where a step stops holding a sticking shaft under LuGre friction (docs/model.md, "LuGre
friction"; ``voltarm.sim.step_size.choose_step`` checks it against RK4's real bound).

The SCARA, no voltage, its horizontal joints nudged (0.01 and -0.02 rad/s, joint3 0.003 m/s)
with LuGre friction whose static torque (2 N m at the shafts) far exceeds every load: in the
model the arm comes to rest with joint3's bristles carrying gravity, ``stiffness z = -r G3``.
For random stiffness (1e3 to 3e5 N m/rad), damping (0.1 to 10 N m s/rad) and substeps (2 to 11)
it runs 1 s and says whether the step brought the arm to rest (every joint below 1e-9 rad/s or
m/s, joint3's bristle within 1e-6 of the closed form), beside h times the fastest stage rate
(``ElectricArm.lugre_stage_rates``). Not a test: it prints the table the bound was read from.

    python bench/lugre_stage_bound.py [--cases 60] [--seed 1]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin

from voltarm import ElectricArm, MotorBank, Robot
from voltarm.actuators.lugre import LuGre

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=60)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    robot = Robot.from_urdf(ROOT / "robots/scara/scara.urdf", end_effector="tool0",
                            locked_joints={"joint4": 0.0})  # fmt: skip
    base = MotorBank.from_yaml(ROOT / "robots/scara/motors.yaml", robot.joint_names)
    q0 = np.array([0.2, 0.8, 0.15])
    g3 = float(pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q0)[2])
    rng = np.random.default_rng(args.seed)
    rows = []
    for _ in range(args.cases):
        s0, s1 = 10 ** rng.uniform(3, 5.5), 10 ** rng.uniform(-1, 1)
        sub = int(rng.integers(2, 12))
        lugre = LuGre.create(robot.joint_names, stiffness=s0, damping=s1, coulomb=1.0,
                             static=2.0, stribeck=0.1)  # fmt: skip
        arm = ElectricArm(robot, dataclasses.replace(base, lugre=lugre), backend="compiled")
        x = arm.initial_state(q0, [0.01, -0.02, 0.003])
        h = 1e-3 / sub
        rates = arm.lugre_stage_rates(x, h)
        assert rates is not None
        zero = np.zeros(3)
        for _ in range(1000):
            x, _ = arm.advance(x, zero, zero, 1e-3, sub, False)
        z = arm.bristle(x)
        assert z is not None
        rest = bool(np.isfinite(x).all() and np.max(np.abs(x[3:6])) < 1e-9
                    and abs(z[2] / (-robot_gear(base) * g3 / s0) - 1) < 1e-6)  # fmt: skip
        rows.append((float(np.max(rates)) * h, rest, s0, s1, sub))
    print(f"{'h x stage rate':>15}  {'at rest':<8}{'stiffness':>11}{'damping':>9}{'substeps':>9}")
    for z_h, rest, s0, s1, sub in sorted(rows):
        print(f"{z_h:15.3f}  {'yes' if rest else 'no':<8}{s0:11.4g}{s1:9.3g}{sub:9d}")
    held = [r[0] for r in rows if r[1]]
    lost = [r[0] for r in rows if not r[1]]
    print(f"\nheld up to {max(held, default=float('nan')):.3f}; "
          f"lost from {min(lost, default=float('nan')):.3f}")  # fmt: skip


def robot_gear(motors: MotorBank) -> float:
    """Joint3's gear [m/rad]."""
    return float(motors.r[2])


if __name__ == "__main__":
    main()
