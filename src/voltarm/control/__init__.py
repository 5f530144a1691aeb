"""Voltage controllers: the paper's task-space law with its adaptive fuzzy estimator, the
baselines, and the registry through which they are found by name.

A controller is one module here (its parameters, its kernel's tuples, its compiled law and
tick, the controller; ``docs/controller.md``) and one line below: importing the module
registers it (:func:`~voltarm.control.base.register` for the name,
:func:`voltarm.kernels.dispatch.register_tick` for the compiled loop).
"""

from voltarm.control.base import (
    CONTROLLERS,
    Controller,
    ControllerParams,
    ControllerSetting,
    ControllerSpec,
    Resolved,
    controller_spec,
    make_controller,
    register,
)

# The controllers, one line each (the registry keeps this order), and the paper's estimator.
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
    "ControllerSetting",
    "ControllerSpec",
    "FuzzyTaskSpaceController",
    "FuzzyTaskSpaceParams",
    "JointPIDController",
    "Resolved",
    "SlidingModeController",
    "TaskPDController",
    "controller_spec",
    "make_controller",
    "register",
]
