"""Robot models: URDF -> Pinocchio, dynamics terms, task-space kinematics and task definitions."""

from voltarm.robot.model import JointInfo, Robot
from voltarm.robot.sources import ARMS, example_robot_data_share, example_robot_urdf
from voltarm.robot.task import Task, damped_solve, orientation_error, orientation_error_jacobian

__all__ = [
    "ARMS",
    "JointInfo",
    "Robot",
    "Task",
    "damped_solve",
    "example_robot_data_share",
    "example_robot_urdf",
    "orientation_error",
    "orientation_error_jacobian",
]
