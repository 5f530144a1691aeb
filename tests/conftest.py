"""Shared fixtures: the reference SCARA, its motors and the electric arm, all real."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from voltarm import ElectricArm, MotorBank, Robot

ROOT = Path(__file__).resolve().parents[1]
SCARA_URDF = ROOT / "robots" / "scara" / "scara.urdf"
SCARA_MOTORS = ROOT / "robots" / "scara" / "motors.yaml"
CONFIGS = ROOT / "configs"


@pytest.fixture(scope="session")
def scara() -> Robot:
    return Robot.from_urdf(SCARA_URDF, end_effector="tool0", locked_joints={"joint4": 0.0})


@pytest.fixture(scope="session")
def scara_motors(scara: Robot) -> MotorBank:
    return MotorBank.from_yaml(SCARA_MOTORS, scara.joint_names)


@pytest.fixture(scope="session")
def scara_arm(scara: Robot, scara_motors: MotorBank) -> ElectricArm:
    return ElectricArm(scara, scara_motors)


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def fuzz_ws(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """The shape fuzzer's work folder (``tests/fuzz_harness.py``), shared by its two modules."""
    from fuzz_harness import workspace

    yield from workspace(tmp_path_factory)
