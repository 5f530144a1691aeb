"""Every error case of the foundation: the exception type and the words of its message."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import SCARA_MOTORS, SCARA_URDF
from voltarm import ElectricArm, MotorBank, Robot
from voltarm.errors import (
    FrameNotFoundError,
    JointNotFoundError,
    MalformedURDFError,
    MotorParameterError,
    NonFiniteStateError,
    RobotModelError,
    StateError,
    UnknownRobotError,
    URDFNotFoundError,
    VoltarmError,
)

GOOD: dict[str, Any] = dict(R=1.6, L=4.8e-3, Kb=0.26, Km=0.26, J=2e-4, B=1e-3, r=0.01, v_max=40.0)
NAMES = ["joint1", "joint2", "joint3"]


def test_missing_urdf(tmp_path: Path) -> None:
    path = tmp_path / "absent.urdf"
    with pytest.raises(URDFNotFoundError, match=r"URDF not found: .*absent\.urdf.*no such file"):
        Robot.from_urdf(path, "tool0")


def test_malformed_xml(tmp_path: Path) -> None:
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="x"><link name="a"/>\n<joint name="j"')
    with pytest.raises(MalformedURDFError, match=r"broken\.urdf.*XML does not parse.*line 2"):
        Robot.from_urdf(path, "a")


def test_incomplete_urdf(tmp_path: Path) -> None:
    path = tmp_path / "nolimit.urdf"
    path.write_text(
        '<robot name="x"><link name="a"/><link name="b"/>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
        '<axis xyz="0 0 1"/></joint></robot>'
    )
    with pytest.raises(MalformedURDFError, match=r"nolimit\.urdf.*<limit>.*missing"):
        Robot.from_urdf(path, "b")


def test_unknown_frame_lists_valid_frames() -> None:
    with pytest.raises(FrameNotFoundError) as info:
        Robot.from_urdf(SCARA_URDF, "gripper", {"joint4": 0.0})
    msg = str(info.value)
    assert "'gripper' is not in the model" in msg
    assert "valid frames:" in msg and "'tool0'" in msg and "'link2'" in msg
    assert "tool0" in info.value.valid


def test_unknown_joint_to_lock() -> None:
    with pytest.raises(JointNotFoundError) as info:
        Robot.from_urdf(SCARA_URDF, "tool0", {"joint5": 0.0})
    msg = str(info.value)
    assert "cannot lock joint 'joint5'" in msg and "valid joints:" in msg and "'joint4'" in msg


def test_lock_value_outside_limits() -> None:
    with pytest.raises(
        RobotModelError, match=r"lock joint 'joint3' at 0.9: outside its limits \[0\.0, 0\.4\]"
    ):
        Robot.from_urdf(SCARA_URDF, "tool0", {"joint3": 0.9})


def test_unknown_example_robot() -> None:
    with pytest.raises(UnknownRobotError, match=r"unknown robot 'ur55'.*'panda'.*'ur5'"):
        Robot.from_example_robot_data("ur55")


def test_motor_table_length_mismatch(scara: Robot) -> None:
    with pytest.raises(MotorParameterError) as info:
        MotorBank.create(joint_names=NAMES, **{**GOOD, "R": [1.6, 1.6]})
    msg = str(info.value)
    assert (
        "'R'" in msg and "2 values for 3 active joints" in msg and "joint1, joint2, joint3" in msg
    )
    four = MotorBank.create(n=4, **GOOD)
    with pytest.raises(MotorParameterError, match=r"4 motors but the robot has 3 active joints"):
        ElectricArm(scara, four)


@pytest.mark.parametrize("bad", [0.0, -1.6, float("nan"), float("inf")])
def test_non_positive_parameter(bad: float) -> None:
    with pytest.raises(MotorParameterError) as info:
        MotorBank.create(joint_names=NAMES, **{**GOOD, "R": [1.6, bad, 1.6]})
    msg = str(info.value)
    assert "'R'" in msg and "joint2" in msg and "not positive and finite" in msg
    assert "armature resistance must be > 0 [ohm]" in msg


def test_missing_and_unknown_parameter() -> None:
    params = dict(GOOD)
    del params["Kb"]
    with pytest.raises(MotorParameterError, match=r"'Kb'.*missing"):
        MotorBank.create(joint_names=NAMES, **params)
    with pytest.raises(MotorParameterError, match=r"'Rs'.*unknown parameter.*valid parameters"):
        MotorBank.create(joint_names=NAMES, **{**GOOD, "Rs": 1.0})


def test_bad_motor_yaml_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "motors.yaml"
    path.write_text(SCARA_MOTORS.read_text().replace("R: 1.6", "R: -1.6"))
    with pytest.raises(MotorParameterError, match=r"'R' in .*motors\.yaml.*not positive"):
        MotorBank.from_yaml(path, NAMES)


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning", "ignore:invalid value:RuntimeWarning")
def test_non_finite_state(scara_arm: ElectricArm) -> None:
    x = np.zeros(9)
    x[4] = np.nan
    with pytest.raises(StateError, match=r"non-finite entries at qd\[joint2\]"):
        scara_arm.check_state(x)
    with pytest.raises(StateError, match=r"shape \(9,\)"):
        scara_arm.check_state(np.zeros(6))
    x = scara_arm.initial_state([0.1, 0.2, 0.1])
    x[6] = 1e308  # an absurd current overflows within one step
    with pytest.raises(NonFiniteStateError, match="non-finite"):
        scara_arm.integrate(x, np.zeros(3), np.zeros(3), 1e-3)


def test_hierarchy() -> None:
    for cls in (URDFNotFoundError, MalformedURDFError, FrameNotFoundError, MotorParameterError):
        assert issubclass(cls, VoltarmError)


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "voltarm.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_cli_prints_errors_without_traceback(tmp_path: Path) -> None:
    res = _cli("info", str(tmp_path / "none.urdf"))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("voltarm:")]
    assert lines == [f"voltarm: error: URDF not found: '{tmp_path / 'none.urdf'}' (no such file)"]
    res = _cli("info", str(SCARA_URDF), "--end-effector", "hand")
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "frame 'hand' is not in the model; valid frames:" in res.stderr


def test_cli_info_prints_the_model() -> None:
    res = _cli("info", str(SCARA_URDF), "--lock", "joint4=0")
    assert res.returncode == 0, res.stderr
    out = res.stdout
    for word in ("joint1", "prismatic", "tool0", "v_max", "D(q)", "G(q)", "-19.62"):
        assert word in out
