"""Actuator models between the controller's voltages and the joints' torques."""

from voltarm.actuators.dc_motor import PARAMETERS, MotorBank

__all__ = ["PARAMETERS", "MotorBank"]
