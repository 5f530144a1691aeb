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
        arm: For a robot with more than one arm (or a torso, a head, wheels): the joints of the
            arm, base to tip. Every other movable joint is always locked, at 0 or the nearest
            limit (:func:`voltarm.robot.model.lock_all_but`). Empty: every joint not in
            ``locked_joints`` is active.
        locked_summary: What is locked, in a few words, for ``voltarm robots``.
    """

    urdf: str
    end_effector: str
    locked_joints: dict[str, float] = field(default_factory=dict)
    description: str = ""
    arm: tuple[str, ...] = ()
    locked_summary: str = "-"


def _chain(prefix: str, names: str, suffix: str = "") -> tuple[str, ...]:
    return tuple(f"{prefix}{n}{suffix}" for n in names.split())


_PR2_ARM = "shoulder_pan shoulder_lift upper_arm_roll elbow_flex forearm_roll wrist_flex wrist_roll"
_BAXTER_ARM = "s0 s1 e0 e1 w0 w1 w2"

#: Arms of example-robot-data, by the name used in configs (``robot.name``). Every fixed-base arm
#: of the package; legged robots, humanoids' legs, hands and flying bases are left out.
ARMS: dict[str, ArmEntry] = {
    "ur3": ArmEntry("ur_description/urdf/ur3_robot.urdf", "tool0", {}, "Universal Robots UR3"),
    "ur5": ArmEntry("ur_description/urdf/ur5_robot.urdf", "tool0", {}, "Universal Robots UR5"),
    "ur10": ArmEntry("ur_description/urdf/ur10_robot.urdf", "tool0", {}, "Universal Robots UR10"),
    "ur3_limited": ArmEntry(
        "ur_description/urdf/ur3_joint_limited_robot.urdf", "tool0", {}, "UR3, joints within +-pi"
    ),
    "ur5_limited": ArmEntry(
        "ur_description/urdf/ur5_joint_limited_robot.urdf", "tool0", {}, "UR5, joints within +-pi"
    ),
    "ur10_limited": ArmEntry(
        "ur_description/urdf/ur10_joint_limited_robot.urdf",
        "tool0",
        {},
        "UR10, joints within +-pi",
    ),
    "panda": ArmEntry(
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
        "Franka Emika Panda, fingers locked",
        locked_summary="fingers",
    ),
    "xarm7": ArmEntry("xarm_description/urdf/xarm7.urdf", "link_eef", {}, "UFACTORY xArm 7"),
    "z1": ArmEntry(
        "z1_description/urdf/z1.urdf",
        "link06",
        {"jointGripper": 0.0},
        "Unitree Z1, gripper locked",
        locked_summary="gripper",
    ),
    "kinova": ArmEntry(
        "kinova_description/robots/kinova.urdf",
        "j2s6s200_end_effector",
        {},
        "Kinova Jaco 2 j2s6s200 (joints 1, 4, 6 continuous; fingers fixed in the URDF)",
    ),
    "so100": ArmEntry(
        "so_arm_description/urdf/so100.urdf",
        "gripper",
        {},
        # its jaw joint and the link it moves are both named "gripper", and Pinocchio's
        # buildReducedModel cannot tell them apart: the jaw stays active
        "SO-100 (LeRobot) arm, jaw active (Pinocchio cannot lock it: joint and link share a name)",
    ),
    "so101": ArmEntry(
        "so_arm_description/urdf/so101.urdf",
        "gripper_frame_link",
        {"gripper": 0.0},
        "SO-101 (LeRobot) arm, jaw locked",
        locked_summary="jaw",
    ),
    "baxter_left": ArmEntry(
        "baxter_description/urdf/baxter.urdf",
        "left_gripper",
        {},
        "Rethink Baxter, left arm",
        _chain("left_", _BAXTER_ARM),
        "head, grippers, right arm",
    ),
    "baxter_right": ArmEntry(
        "baxter_description/urdf/baxter.urdf",
        "right_gripper",
        {},
        "Rethink Baxter, right arm",
        _chain("right_", _BAXTER_ARM),
        "head, grippers, left arm",
    ),
    "talos_left_arm": ArmEntry(
        "talos_data/robots/talos_left_arm.urdf",
        "wrist_left_ft_tool_link",
        {"gripper_left_joint": 0.0},
        "PAL Talos, left arm from joint 2 (its own fixed-base URDF)",
        locked_summary="gripper",
    ),
    "talos_left": ArmEntry(
        "talos_data/robots/talos_reduced.urdf",
        "wrist_left_ft_tool_link",
        {},
        "PAL Talos, left arm of the humanoid fixed at its base link",
        _chain("arm_left_", "1 2 3 4 5 6 7", "_joint"),
        "legs, torso, head, right arm, grippers",
    ),
    "talos_right": ArmEntry(
        "talos_data/robots/talos_reduced.urdf",
        "wrist_right_ft_tool_link",
        {},
        "PAL Talos, right arm of the humanoid fixed at its base link",
        _chain("arm_right_", "1 2 3 4 5 6 7", "_joint"),
        "legs, torso, head, left arm, grippers",
    ),
    "tiago": ArmEntry(
        "tiago_description/robots/tiago_no_hand.urdf",
        "arm_tool_link",
        {},
        "PAL TIAGo arm on its fixed base",
        _chain("arm_", "1 2 3 4 5 6 7", "_joint"),
        "wheels, torso lift, head",
    ),
    "tiago_pro": ArmEntry(
        "tiago_pro_description/robots/tiago_pro.urdf",
        "arm_left_tool_link",
        {},
        "PAL TIAGo Pro, left arm",
        _chain("arm_left_", "1 2 3 4 5 6 7", "_joint"),
        "wheels, torso, head, grippers, right arm",
    ),
    "pr2_left": ArmEntry(
        "pr2_description/urdf/pr2.urdf",
        "l_gripper_tool_frame",
        {},
        "Willow Garage PR2, left arm (forearm and wrist roll continuous)",
        _chain("l_", _PR2_ARM, "_joint"),
        "torso, head, laser, grippers, right arm",
    ),
    "pr2_right": ArmEntry(
        "pr2_description/urdf/pr2.urdf",
        "r_gripper_tool_frame",
        {},
        "Willow Garage PR2, right arm (forearm and wrist roll continuous)",
        _chain("r_", _PR2_ARM, "_joint"),
        "torso, head, laser, grippers, left arm",
    ),
    "double_pendulum": ArmEntry(
        "double_pendulum_description/urdf/double_pendulum.urdf",
        "link2",
        {},
        "double pendulum, revolute with limits [0, 0] in its URDF (monitor.joint_limits: false)",
    ),
    "double_pendulum_continuous": ArmEntry(
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
        "link2",
        {},
        "double pendulum with continuous joints",
    ),
    "double_pendulum_simple": ArmEntry(
        "double_pendulum_description/urdf/double_pendulum_simple.urdf",
        "link3",
        {},
        "double pendulum with a tip link, limits [0, 0] in its URDF (monitor.joint_limits: false)",
    ),
    "asr_twodof": ArmEntry(
        "asr_twodof_description/urdf/TwoDofs.urdf", "Tip", {}, "ASR planar two-link arm"
    ),
    "finger_edu": ArmEntry(
        "finger_edu_description/robots/finger_edu.urdf",
        "finger_tip_link",
        {},
        "Open Dynamic Robot Initiative finger (educational)",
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
