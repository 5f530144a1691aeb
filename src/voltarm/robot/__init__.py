"""Robot models: URDF -> Pinocchio, dynamics terms, task-space kinematics."""

from voltarm.robot.model import JointInfo, Robot
from voltarm.robot.sources import ARMS, example_robot_data_share, example_robot_urdf

__all__ = ["ARMS", "JointInfo", "Robot", "example_robot_data_share", "example_robot_urdf"]
