"""``voltarm robots``: the fixed-base arms of example-robot-data voltarm knows, by name."""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("robots", help="list the arms of example-robot-data voltarm knows")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print one line per arm: its name, DOF, task frame, locked joints and description."""
    from voltarm.robot import ARMS, Robot

    rows = []
    for name, entry in ARMS.items():
        robot = Robot.from_example_robot_data(name)
        rows.append(
            (name, str(robot.nv), robot.end_effector, entry.locked_summary, entry.description)
        )
    w = [max(len(r[i]) for r in rows) + 2 for i in range(4)]
    print(f"{'name':<{w[0]}}{'DOF':<{w[1] + 1}}{'task frame':<{w[2]}}{'locked':<{w[3]}}description")
    for name, dof, frame, locked, description in rows:
        print(f"{name:<{w[0]}}{dof:<{w[1] + 1}}{frame:<{w[2]}}{locked:<{w[3]}}{description}")
    print("\nuse one in an experiment with   robot: {name: NAME}   (voltarm info NAME for details)")
    return 0
