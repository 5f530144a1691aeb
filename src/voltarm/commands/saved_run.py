"""What ``voltarm play`` and ``voltarm export`` share: their options, and a saved run's robot
rebuilt from the run folder alone."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from voltarm.cli_args import positive_number


def add_playback_options(p: argparse.ArgumentParser) -> None:
    """The run folder and the options of a playback: speed, frame rate, meshes."""
    p.add_argument("run_dir", help="a run folder written by `voltarm run`")
    p.add_argument(
        "--speed", type=positive_number, default=1.0, help="playback speed (1 = real time)"
    )
    p.add_argument("--fps", type=positive_number, default=30.0, help="frames per simulated second")
    p.add_argument(
        "--geometry", choices=("visual", "collision"), default="visual",
        help="meshes to draw (collision meshes are lighter)",
    )  # fmt: skip


def robot_of_run(folder: Path, result: Any, geometry: str) -> Any:
    """The robot of a run folder (:func:`run_robot`) with its record ``result`` checked
    against it; a note is printed when the meshes of ``geometry`` cannot all be drawn."""
    from voltarm.runs import RESULTS
    from voltarm.sim.record_check import check_matches_robot
    from voltarm.viz.scene import drawable_geometry

    robot = run_robot(folder)
    check_matches_robot(result, robot.nq, folder / RESULTS)
    _, note = drawable_geometry(robot, geometry)
    if note:
        print(f"voltarm: note: {note}", file=sys.stderr)
    return robot


def run_robot(folder: Path) -> Any:
    """The robot a run folder simulated, rebuilt from its resolved ``config.yaml`` and the copy
    of its URDF in ``robot/`` (so that it works after the source URDF changed or vanished)."""
    from voltarm.config import load_config
    from voltarm.errors import RunDirectoryError
    from voltarm.experiment import build_robot
    from voltarm.runs import CONFIG, ROBOT_URDF

    if not (folder / CONFIG).is_file():
        raise RunDirectoryError(
            f"run folder {str(folder)!r} has no {CONFIG}: cannot rebuild its robot"
        )
    updates: dict[str, str] = {}
    if (folder / ROBOT_URDF).is_file():  # (a link that loops is no file)
        updates = {"robot.urdf": str((folder / ROBOT_URDF).resolve())}
    return build_robot(load_config(folder / CONFIG, updates=updates))
