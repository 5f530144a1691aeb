"""Actuator models between the controller's voltages and the joints' torques."""

from voltarm.actuators.dc_motor import PARAMETERS, REFERENCE_MOTOR, MotorBank

__all__ = ["PARAMETERS", "REFERENCE_MOTOR", "MotorBank"]
