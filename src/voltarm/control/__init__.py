"""Voltage controllers: the paper's task-space law with its adaptive fuzzy estimator, and a registry
through which later controllers are added (one file each)."""

from voltarm.control.base import (
    CONTROLLERS,
    Controller,
    ControllerParams,
    ControllerSpec,
    controller_spec,
    make_controller,
    register,
)
from voltarm.control.computed_voltage import ComputedVoltageController
from voltarm.control.fuzzy import AdaptiveFuzzyEstimator
from voltarm.control.fuzzy_task_space import FuzzyTaskSpaceController, FuzzyTaskSpaceParams
from voltarm.control.joint_pid import JointPIDController
from voltarm.control.sliding_mode import SlidingModeController
from voltarm.control.task_pd import TaskPDController

__all__ = [
    "CONTROLLERS",
    "AdaptiveFuzzyEstimator",
    "ComputedVoltageController",
    "Controller",
    "ControllerParams",
    "ControllerSpec",
    "FuzzyTaskSpaceController",
    "FuzzyTaskSpaceParams",
    "JointPIDController",
    "SlidingModeController",
    "TaskPDController",
    "controller_spec",
    "make_controller",
    "register",
]
