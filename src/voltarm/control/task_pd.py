"""Baseline: the paper's task-space voltage law without the estimator,
``v = Jh^-1 (A_d + kd ed + kp e)`` (eq. 16 with f = 0)."""

from __future__ import annotations

import numpy as np
from pydantic import Field, PositiveFloat

from voltarm.actuators import MotorBank
from voltarm.control.base import Controller, ControllerParams, register
from voltarm.control.common import TaskErrors, inverse, publish, task_telemetry
from voltarm.robot import Robot, Task

FloatArray = np.ndarray


class TaskPDParams(ControllerParams):
    """Gains [1/s^2, 1/s], the controller's Jacobian scale and the inverse's damping [m/rad]."""

    kp: PositiveFloat = 388.0
    kd: PositiveFloat = 108.0
    jacobian_scale: PositiveFloat = 1.0
    damping: float = Field(default=0.0, ge=0.0)


@register("task_pd", TaskPDParams)
class TaskPDController(Controller):
    """Task-space PD voltage law (the paper's law without its fuzzy estimator)."""

    def __init__(
        self, robot: Robot, motors: MotorBank, sampling_period: float, params: TaskPDParams,
        task: Task | None = None,
    ) -> None:  # fmt: skip
        super().__init__(robot, motors, sampling_period)
        self.params = params
        self.task = task if task is not None else Task(robot)
        self.errors = TaskErrors(self.task, sampling_period)
        self.telemetry = task_telemetry(self.task.m, robot.nv)

    def reset(self) -> None:
        """Forget the previous task velocity."""
        self.errors.reset()

    def step(
        self, t: float, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """``v = Jh^-1 (A_d + kd ed + kp e)``."""
        p = self.params
        X, J, e, ed, edd, a_ref = self.errors(q, qd, x_d, v_d, a_d)
        publish(self.telemetry, X, J, e, ed, edd)
        return inverse(p.jacobian_scale * J, a_ref + p.kd * ed + p.kp * e, p.damping)
