"""The models the compiled laws take, built from the robot layer's objects: the kinematic tree
of a robot and the task of a :class:`voltarm.robot.Task`."""

from __future__ import annotations

from typing import Any

import numpy as np

from voltarm.errors import BackendError
from voltarm.kernels.task import TaskKernel
from voltarm.kernels.tree import KinematicTree, Tree


def task_kernel(task: Any, sampling_period: float) -> TaskKernel:
    """The task for the compiled laws (its desired orientation is copied at each reset)."""
    robot = task.robot
    frame = robot.model.frames[robot.frame_id]
    return TaskKernel(
        rows=np.array(task.rows, dtype=np.int64),
        pose=task.kind == "pose",
        frame_joint=int(frame.parentJoint) - 1,
        frame_rot=np.array(frame.placement.rotation),
        frame_pos=np.array(frame.placement.translation),
        R_desired=np.array(task.R_desired, dtype=float),
        T=float(sampling_period),
    )


def kernel_tree(robot: Any) -> Tree | None:
    """The kinematic model of the compiled laws, or None for joints the kernels do not know."""
    try:
        return KinematicTree.from_pinocchio(robot.model).kernel()
    except BackendError:
        return None
