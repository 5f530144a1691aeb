"""A new user's first minutes on a new arm: ``info`` by name and with the motors a run uses,
the task point as a frame's origin, ``--set`` on paths, the arm and the motors, the initial
configuration against the limits, collision geometry that is not there, the info table and the
run header."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import CONFIGS, SCARA_MOTORS, SCARA_URDF
from test_any_arm import ARM_URDF
from voltarm import MotorBank, cli
from voltarm.config import load_config
from voltarm.errors import ConfigError, VoltarmError
from voltarm.experiment import Experiment, build_motors, build_robot

SIM1 = CONFIGS / "scara_sim1.yaml"


def _table_r(out: str, joints: list[str]) -> list[float]:
    """The gear column (r, the 7th parameter) of the motor table printed by ``info``."""
    rows = [line.split() for line in out.splitlines() if line.split()[:1] in ([j] for j in joints)]
    return [float(r[7]) for r in rows if len(r) == 9]


def test_info_takes_a_robot_name_of_the_robots_list(capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["info", "ur5"]) == 0
    out = capsys.readouterr().out
    assert "shoulder_pan_joint" in out and "task frame tool0" in out
    assert "v_max" in out  # a motor table, not "no motor table"


def test_info_shows_the_motors_a_run_uses(capsys: pytest.CaptureFixture) -> None:
    # a run without a motors: section uses the default sized from the effort limits, whatever
    # lies beside the URDF
    raw = yaml.safe_load(SIM1.read_text())
    loaded = load_config(SIM1, ["motors=null"])
    robot = build_robot(loaded)
    run_motors = build_motors(loaded, robot)
    assert cli.main(["info", str(SCARA_URDF), "--lock", "joint4=0"]) == 0
    out = capsys.readouterr().out
    assert "no motor table" not in out
    assert "the default of a run without a motors: section" in out
    assert "used only by a config that names it" in out  # the motors.yaml beside the URDF
    np.testing.assert_allclose(_table_r(out, robot.joint_names), run_motors.r, rtol=1e-4)
    # --motors FILE shows that table, the one a config naming it runs with
    assert raw["motors"].endswith("motors.yaml")
    assert cli.main(["info", str(SCARA_URDF), "--lock", "joint4=0", "--motors",
                     str(SCARA_MOTORS)]) == 0  # fmt: skip
    out = capsys.readouterr().out
    named = MotorBank.from_yaml(SCARA_MOTORS, robot.joint_names)
    np.testing.assert_allclose(_table_r(out, robot.joint_names), named.r, rtol=1e-4)


def test_the_task_point_is_a_frame_origin_and_a_frame_on_an_axis_is_named_as_the_cause(
    capsys: pytest.CaptureFixture,
) -> None:
    assert cli.main(["info", str(SCARA_URDF), "--lock", "joint4=0"]) == 0
    out = capsys.readouterr().out
    assert "(the task point is this frame's origin)" in out and "warning" not in out
    # link2's origin is on joint2's axis: joint2 cannot move it
    assert cli.main(["info", str(SCARA_URDF), "--lock", "joint4=0", "--end-effector",
                     "link2"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "lies on the axis of joint 'joint2'" in out
    with pytest.raises(ConfigError) as info:
        Experiment.build(load_config(SIM1, ["robot.end_effector=link2"]))
    msg = str(info.value)
    assert "origin of frame 'link2'" in msg and "joint 'joint2'" in msg
    assert "likely cause" in msg


def test_set_help_says_paths_are_relative_to_the_config_file() -> None:
    parser = cli.build_parser()
    subparsers = next(a for a in parser._actions if a.dest == "command")
    choices = subparsers.choices
    assert isinstance(choices, dict)
    for command in ("run", "check", "tune"):
        text = " ".join(choices[command].format_help().split())
        assert "relative to the config file" in text, command


def test_set_robot_urdf_switches_from_a_robot_name(tmp_path: Path) -> None:
    config = tmp_path / "named.yaml"
    raw = yaml.safe_load(SIM1.read_text())
    raw["robot"] = {"name": "ur5"}
    raw.pop("motors")
    raw["trajectory"]["relative"] = True
    config.write_text(yaml.safe_dump(raw))
    (tmp_path / "arm.urdf").write_text(ARM_URDF)
    # no --set robot.name=null, and the path is relative to the config file
    loaded = load_config(config, ["robot.urdf=arm.urdf", "robot.end_effector=tool"])
    assert loaded.config.robot.name is None
    assert loaded.config.robot.urdf == tmp_path / "arm.urdf"
    assert build_robot(loaded).nv == 3
    # the other way: the SCARA's task frame, locked joint and seed go with it
    loaded = load_config(SIM1, ["robot.name=ur5"])
    sec = loaded.config.robot
    assert sec.urdf is None and sec.name == "ur5"
    assert sec.locked_joints == {} and sec.initial.ik_seed is None
    assert build_robot(loaded).nv == 6
    # a key of the new arm given in the same --set list is kept
    loaded = load_config(SIM1, ["robot.name=ur5", "robot.end_effector=wrist_3_link"])
    assert loaded.config.robot.end_effector == "wrist_3_link"


@pytest.mark.parametrize("base", ["file", "defaults"])
def test_a_partial_motor_override_on_top_of_the_file_or_the_defaults(base: str) -> None:
    pre = [] if base == "file" else ["motors=null"]
    plain = load_config(SIM1, pre)
    robot = build_robot(plain)
    reference = build_motors(plain, robot)
    loaded = load_config(SIM1, [*pre, "motors.r=0.02"])
    motors = build_motors(loaded, robot)
    np.testing.assert_array_equal(motors.r, [0.02] * 3)
    for name in ("R", "L", "Kb", "Km", "J", "B", "v_max"):
        np.testing.assert_array_equal(getattr(motors, name), getattr(reference, name))
    exp = Experiment.build(load_config(SIM1, [*pre, "motors.r=0.02", "duration=0.02"]))
    assert exp.run().completed


def test_a_bad_motor_override_names_the_key_without_pydantic_internals() -> None:
    with pytest.raises(ConfigError) as info:
        load_config(SIM1, ["motors.r=abc"])
    msg = str(info.value)
    assert "motors.r:" in msg and "'abc'" in msg
    for internal in ("MotorTable", "lax-or-strict", "function-after", "list[float]", "Path"):
        assert internal not in msg
    with pytest.raises(ConfigError) as info:
        load_config(SIM1, ["motors.Rx=1"])
    assert "motors.Rx: unknown key (valid keys: file, R, L" in str(info.value)


def test_the_initial_configuration_is_checked_against_the_limits_naming_the_joint() -> None:
    with pytest.raises(ConfigError) as info:
        Experiment.build(
            load_config(SIM1, ["robot.initial.ik_seed=null", "robot.initial.q=[0, 2.7, 0.1]"])
        )
    msg = str(info.value)
    assert "joint 'joint2' starts at 2.7 rad, outside its limits [-2.6, 2.6]" in msg
    assert "robot.initial.q" in msg
    # the check follows monitor.joint_limits, as the run's own check does
    exp = Experiment.build(load_config(SIM1, [
        "robot.initial.ik_seed=null", "robot.initial.q=[0, 2.7, 0.1]",
        "monitor.joint_limits=false", "monitor.check_path=false",
    ]))  # fmt: skip
    assert exp.x0[1] == pytest.approx(2.7)


def test_export_collision_geometry_of_a_urdf_without_collision_tags(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    assert "<collision" not in SCARA_URDF.read_text()
    assert cli.main(["run", str(SIM1), "--out", str(tmp_path / "runs"), "--quiet",
                     "--set", "duration=0.05", "--no-figures", "--no-playback"]) == 0  # fmt: skip
    (folder,) = (tmp_path / "runs").iterdir()
    capsys.readouterr()
    html = tmp_path / "x.html"
    assert cli.main(["export", str(folder), "--html", str(html), "--geometry", "collision"]) == 0
    err = capsys.readouterr().err
    assert "has no <collision> geometry: drawing its <visual>" in err
    assert html.stat().st_size > 1000


def test_export_refuses_a_urdf_with_no_geometry_at_all(tmp_path: Path) -> None:
    from voltarm import Robot
    from voltarm.viz.scene import drawable_geometry

    bare = ARM_URDF
    while "<visual>" in bare:
        start = bare.index("<visual>")
        bare = bare[:start] + bare[bare.index("</visual>") + len("</visual>") :]
    (tmp_path / "bare.urdf").write_text(bare)
    robot = Robot.from_urdf(tmp_path / "bare.urdf", "tool")
    with pytest.raises(VoltarmError, match="no <visual> or <collision> geometry"):
        drawable_geometry(robot, "collision")


def test_info_keeps_the_columns_apart_for_long_joint_names(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    long = {"yaw": "a_vendor_s_very_long_base_yaw_joint_name", "shoulder": "shoulder_pitch_joint_2"}
    text = ARM_URDF
    for short, name in long.items():
        text = text.replace(f'joint name="{short}"', f'joint name="{name}"')
    (tmp_path / "arm.urdf").write_text(text)
    assert cli.main(["info", str(tmp_path / "arm.urdf"), "--end-effector", "tool"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith(tuple(long.values()))]
    assert len(rows) == 2 * 2  # the joint table and the motor table
    for row in rows:
        name = row.split()[0]
        assert row.startswith(name + "  ")  # two spaces at least before the next column
    joint_rows = [row.split() for row in rows if "revolute" in row]
    assert [len(r) for r in joint_rows] == [6, 6]


def test_the_run_header_uses_the_config_s_robot_name(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    (tmp_path / "xarm_like.urdf").write_text(ARM_URDF.replace('name="handmade"', 'name="UF_ROBOT"'))
    config = {
        "name": "header",
        "robot": {"urdf": "xarm_like.urdf", "end_effector": "tool",
                  "initial": {"q": [0.3, -0.5, 1.2]}},
        "controller": {"type": "fuzzy_task_space", "kd": 40.0, "alpha": 0.05},
        "trajectory": {"type": "circle", "relative": True, "center": [0, 0, 0], "radius": 0.05,
                       "period": 4.0},
        "duration": 0.02,
        "sampling_period": 0.001,
    }  # fmt: skip
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(config))
    code = cli.main(["run", str(tmp_path / "exp.yaml"), "--out", str(tmp_path / "runs"),
                     "--quiet", "--no-figures", "--no-playback"])  # fmt: skip
    assert code == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert header.startswith("header: xarm_like (3 joints)"), header
    assert "UF_ROBOT" not in header
