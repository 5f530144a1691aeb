"""Cost of the plant's hot path on the reference SCARA, for each backend: one
``arm.derivative`` and one sampling period ``arm.advance(..., substeps=4)``, in microseconds
(median of repeated timings).

    python bench/bench_plant.py
"""

from __future__ import annotations

import statistics
import timeit
from pathlib import Path

import numpy as np

from voltarm import MotorBank, Robot
from voltarm.plants import CompiledArm, ElectricArm, PinocchioArm

ROOT = Path(__file__).resolve().parents[1]


def _median_us(fn: object, number: int, repeat: int = 7) -> float:
    times = timeit.repeat(fn, number=number, repeat=repeat)  # type: ignore[arg-type]
    return statistics.median(times) / number * 1e6


def main() -> None:
    robot = Robot.from_urdf(ROOT / "robots/scara/scara.urdf", "tool0", {"joint4": 0.0})
    motors = MotorBank.from_yaml(ROOT / "robots/scara/motors.yaml", robot.joint_names)
    v = np.array([10.0, -5.0, 3.0])
    phi = np.zeros(3)
    print("SCARA plant (3 joints), median of 7 repetitions")
    for cls in (CompiledArm, PinocchioArm):
        arm: ElectricArm = cls(robot, motors)
        x = arm.initial_state([0.3, 1.2, 0.2], [0.1, -0.2, 0.05], [1.0, -2.0, 0.5])
        arm.advance(x, v, phi, 1e-3, 4)  # compiled: load the kernels first
        deriv = _median_us(lambda: arm.derivative(x, v, phi), 20_000)  # noqa: B023
        period = _median_us(lambda: arm.advance(x, v, phi, 1e-3, 4), 2_000)  # noqa: B023
        print(f"  {arm.backend}:")
        print(f"    arm.derivative                    {deriv:8.2f} us")
        print(f"    arm.advance(dt=1 ms, 4 substeps)  {period:8.2f} us   (16 derivatives)")
        print(f"    12 s of Simulation 1 (12000 periods): {period * 12000 / 1e6:.2f} s of plant")


if __name__ == "__main__":
    main()
