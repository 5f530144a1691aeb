"""``voltarm info URDF|NAME``: a robot's joints, frames, motors and dynamics at one posture.

A URDF file is probed for its task frame first (``tool0`` if it has one, else its last link,
the usual tool of a serial chain); a name of ``voltarm robots`` is an arm of example-robot-data
with its own task frame and locked joints.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from voltarm.cli_args import assignments, finite_number


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("info", help="print a robot's joints, frames, motors and dynamics")
    p.add_argument("urdf", help="URDF file, or a robot name of `voltarm robots`")
    p.add_argument(
        "--end-effector", help="task frame (default: the robot's, or tool0, or the last link)"
    )
    p.add_argument(
        "--lock", action="append", default=[], metavar="JOINT=VALUE", help="lock a joint"
    )
    p.add_argument(
        "--motors",
        help="motor table YAML (default: the motors a run uses without a motors: section)",
    )
    p.add_argument("--q", help="configuration, comma-separated (default: neutral)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the robot, its joints and frames, its motors and ``X, D, G`` at ``--q``."""
    import numpy as np

    robot, urdf = _robot(args)
    np.set_printoptions(precision=5, suppress=True, linewidth=100)
    given = [finite_number(s, "--q") for s in args.q.split(",")] if args.q else None
    q = robot.neutral() if given is None else np.array(given)
    if q.shape != (robot.nq,):
        from voltarm.errors import ConfigError

        raise ConfigError(f"--q needs {robot.nq} comma-separated values, got {q.size}")
    _print_joints(robot, urdf, q)
    _print_motors(robot, urdf, args.motors)
    print()
    print(f"at q = {q}  [rad, m]")
    print(f"task position X(q) [m]\n{robot.task_position(q)}")
    print(f"D(q) [kg m^2, kg]\n{robot.mass_matrix(q)}")
    print(f"G(q) [N m, N]\n{robot.gravity(q)}")
    return 0


def _robot(args: argparse.Namespace) -> tuple[Any, Path]:
    """The robot the arguments name, and its URDF file."""
    from voltarm.robot import ARMS, Robot

    locked = {
        k: finite_number(v, f"--lock {k}") for k, v in assignments(args.lock, "--lock").items()
    }
    urdf = Path(args.urdf)
    if args.urdf in ARMS and not urdf.is_file():  # a robot name of example-robot-data
        robot = Robot.from_example_robot_data(args.urdf, args.end_effector, locked or None)
        return robot, robot.urdf_path
    probe = Robot.from_urdf(urdf, end_effector=default_frame(urdf), locked_joints=locked)
    ee = args.end_effector or probe.end_effector
    robot = probe if ee == probe.end_effector else Robot.from_urdf(urdf, ee, locked)
    return robot, urdf


def _print_joints(robot: Any, urdf: Path, q: Any) -> None:
    print(f"robot      {robot.name}  ({urdf})")
    print(f"active     {robot.nv} joints; locked: {robot.locked_joints or 'none'}")
    print(f"task frame {robot.end_effector}  (the task point is this frame's origin)")
    hint = robot.axis_hint(q)
    if hint:
        print(f"warning:   {hint[2:]}")
    print()
    w = max([14, *(len(j.name) + 2 for j in robot.joints)])
    wt = max([12, *(len(j.kind) + 2 for j in robot.joints)])
    print(f"{'joint':<{w}}{'type':<{wt}}{'lower':>10}{'upper':>10}{'effort':>10}{'velocity':>10}")
    for j in robot.joints:
        print(
            f"{j.name:<{w}}{j.kind:<{wt}}{j.lower:>10.4g}{j.upper:>10.4g}{j.effort:>10.4g}"
            f"{j.velocity:>10.4g}"
        )
    print()
    print("frames     " + ", ".join(robot.frame_names))
    print()


def _print_motors(robot: Any, urdf: Path, table: str | None) -> None:
    """The motors a run uses: the table ``--motors`` names, else the default sized from the
    effort limits (a motors.yaml beside the URDF is not read by a run unless named)."""
    from voltarm.actuators import MotorBank

    if table:
        motors = MotorBank.from_yaml(table, robot.joint_names)
        print(f"motors ({table})")
    else:
        motors = MotorBank.for_effort_limits(robot.joint_names, [j.effort for j in robot.joints])
        print(
            "motors     the default of a run without a motors: section (the reference motor, "
            "gears sized from the effort limits)"
        )
        beside = urdf.parent / "motors.yaml"
        if beside.is_file():
            print(
                f"           {beside} is used only by a config that names it "
                f"(motors: {beside.name}); voltarm info --motors {beside} shows it"
            )
    print(motors.table())


def default_frame(urdf: Path) -> str:
    """``tool0`` if the URDF has it, else the last link (the usual tool of a serial chain)."""
    import xml.etree.ElementTree as ET

    from voltarm.errors import MalformedURDFError, URDFNotFoundError

    if not urdf.is_file():
        raise URDFNotFoundError(str(urdf), "no such file")
    try:
        links = [e.get("name", "") for e in ET.parse(urdf).getroot().iter("link")]
    except ET.ParseError as exc:
        raise MalformedURDFError(str(urdf), f"XML does not parse: {exc}") from exc
    if not links:
        raise MalformedURDFError(str(urdf), "no <link> in the description")
    return "tool0" if "tool0" in links else links[-1]
