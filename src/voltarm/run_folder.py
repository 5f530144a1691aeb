"""The layout of a run folder: its file names, ``summary.json``, the date-time in its name, and
the copy of the robot (:mod:`voltarm.runs` writes and reads run folders with them)."""

from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from datetime import datetime
from pathlib import Path
from typing import Any

import yaml

from voltarm.analysis.metrics import json_safe

RESULTS = "results.npz"
SUMMARY = "summary.json"
CONFIG = "config.yaml"
FIGURES = "figures"
PLAYBACK = "playback.html"
ROBOT = "robot"
ROBOT_URDF = "robot/robot.urdf"
ROBOT_MOTORS = "robot/motors.yaml"
#: What ``summary.json`` says of a product not written yet.
PENDING = "pending"


def stamp() -> str:
    """The date-time part of a run folder's name."""
    return datetime.now().strftime("%Y%m%d-%H%M%S")


def write_summary(folder: Path, summary: Mapping[str, Any]) -> None:
    """``summary.json``, strict JSON, replaced atomically."""
    tmp = folder / (SUMMARY + ".partial")
    tmp.write_text(json.dumps(json_safe(dict(summary)), indent=2, allow_nan=False) + "\n")
    tmp.replace(folder / SUMMARY)


def copy_robot(
    folder: Path, urdf: Path | None, motors: Mapping[str, Any], package_dirs: tuple[Path, ...] = ()
) -> None:
    """``robot/robot.urdf`` (a user URDF, with the meshes it names by a local path copied to
    ``robot/meshes/`` and renamed in the copy) and ``robot/motors.yaml``. ``package://`` meshes
    and the arms of example-robot-data (``urdf`` None) are referred to, not copied. A mesh
    outside the URDF's folder and ``package_dirs`` is refused
    (:func:`voltarm.robot.meshes.confine`).

    Raises:
        MeshPathError: For a mesh path that leads outside.
    """
    robot = folder / ROBOT
    robot.mkdir(exist_ok=True)
    (folder / ROBOT_MOTORS).write_text(yaml.safe_dump(dict(motors), sort_keys=False))
    if urdf is None:
        return
    from voltarm.robot.meshes import confine

    tree = ET.parse(urdf)
    meshes = robot / "meshes"
    for i, mesh in enumerate(tree.getroot().iter("mesh")):
        name = mesh.get("filename", "")
        if not name or name.startswith("package://"):
            continue
        source = confine(name, urdf, [urdf.parent, *package_dirs])  # never a file from outside
        if source is None or not source.is_file():
            continue
        meshes.mkdir(exist_ok=True)
        target = meshes / f"{i}_{source.name}"
        shutil.copyfile(source, target)
        mesh.set("filename", f"meshes/{target.name}")
    tree.write(folder / ROBOT_URDF, encoding="unicode", xml_declaration=True)
