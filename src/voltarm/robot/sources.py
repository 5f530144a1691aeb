"""Where robot descriptions come from: URDF files and the arms of ``example-robot-data``.

The PyPI package ``example-robot-data`` ships no Python module; it installs its URDFs and meshes
under ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``. Its URDFs name meshes as
``package://example-robot-data/robots/...``, so the package directory to resolve them is the
``share`` folder above it.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from pathlib import Path

from voltarm.errors import UnknownRobotError, URDFNotFoundError


@dataclass(frozen=True)
class ArmEntry:
    """An arm of ``example-robot-data`` that voltarm knows how to drive.

    Attributes:
        urdf: Path of the URDF relative to the package's ``robots`` folder.
        end_effector: Default task frame.
        locked_joints: Joints locked by default (grippers), name -> value [rad or m].
        description: One line for ``voltarm robots``.
    """

    urdf: str
    end_effector: str
    locked_joints: dict[str, float] = field(default_factory=dict)
    description: str = ""


#: Arms of example-robot-data, by the name used in configs (``robot.name``).
ARMS: dict[str, ArmEntry] = {
    "ur3": ArmEntry("ur_description/urdf/ur3_robot.urdf", "tool0", {}, "Universal Robots UR3"),
    "ur5": ArmEntry("ur_description/urdf/ur5_robot.urdf", "tool0", {}, "Universal Robots UR5"),
    "ur10": ArmEntry("ur_description/urdf/ur10_robot.urdf", "tool0", {}, "Universal Robots UR10"),
    "panda": ArmEntry(
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
        "Franka Emika Panda, fingers locked",
    ),
    "xarm7": ArmEntry("xarm_description/urdf/xarm7.urdf", "link_eef", {}, "UFACTORY xArm 7"),
    "z1": ArmEntry(
        "z1_description/urdf/z1.urdf", "link06", {"jointGripper": 0.0}, "Unitree Z1, gripper locked"
    ),
}


def example_robot_data_share() -> Path:
    """The ``share`` folder that holds ``example-robot-data/robots``.

    Returns:
        The folder to pass as a package directory for ``package://example-robot-data/...`` paths.

    Raises:
        URDFNotFoundError: If the package is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise URDFNotFoundError(
            "example-robot-data", "the package is not installed: pip install example-robot-data"
        ) from exc
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    if not (share / "example-robot-data" / "robots").is_dir():
        raise URDFNotFoundError(str(share), "example-robot-data is installed without its robots")
    return share


def example_robot_urdf(name: str) -> tuple[Path, ArmEntry]:
    """Path of the URDF of a known arm of ``example-robot-data``.

    Args:
        name: A key of :data:`ARMS` (``"ur5"``, ``"panda"``, ...).

    Returns:
        The URDF path and the arm's entry.

    Raises:
        UnknownRobotError: If the name is not a known arm.
        URDFNotFoundError: If the package or the file is missing.
    """
    if name not in ARMS:
        raise UnknownRobotError(name, sorted(ARMS))
    entry = ARMS[name]
    path = example_robot_data_share() / "example-robot-data" / "robots" / entry.urdf
    if not path.is_file():
        raise URDFNotFoundError(str(path), f"robot {name!r} is missing from example-robot-data")
    return path, entry
