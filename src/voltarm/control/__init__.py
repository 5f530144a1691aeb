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
from voltarm.control.fuzzy import AdaptiveFuzzyEstimator
from voltarm.control.fuzzy_task_space import FuzzyTaskSpaceController, FuzzyTaskSpaceParams

__all__ = [
    "CONTROLLERS",
    "AdaptiveFuzzyEstimator",
    "Controller",
    "ControllerParams",
    "ControllerSpec",
    "FuzzyTaskSpaceController",
    "FuzzyTaskSpaceParams",
    "controller_spec",
    "make_controller",
    "register",
]
