"""Rule 1 of ``gains: auto`` and the generalised law's voltage scale ``Sigma``
(``controller.voltage_scale``; docs/gains.md, sections 2 and 3).

The paper's law adds a joint acceleration to a voltage; voltarm multiplies the law's two solved
terms by ``Sigma`` [V s^2/rad, or V s^2/m], the voltages that accelerate the nominal arm at rest
by a unit joint acceleration with the current in steady state:

    Sigma = diag(r R / Km) (D(q0) + diag(J / r^2))

``Sigma = I`` (the default) is the paper's law exactly; ``gains: auto`` takes ``Sigma`` from the
model at the initial configuration (rule 1).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.errors import ConfigError
from voltarm.robot import Robot

FloatArray = np.ndarray


def model_voltage_scale(robot: Robot, motors: MotorBank, q: FloatArray) -> FloatArray:
    """``Sigma = diag(r R / Km) (D(q) + diag(J / r^2))`` [V s^2/rad or V s^2/m], n x n.

    The voltages that accelerate the nominal arm at rest by a unit joint acceleration with the
    current in steady state; its diagonal is ``sigma_i = r_i R_i (D_ii + J_i / r_i^2) / Km_i``.

    Args:
        robot: The nominal rigid body.
        motors: The nominal motors.
        q: The configuration (the initial one in a run).
    """
    D = robot.mass_matrix(np.asarray(q, dtype=float))
    r = np.asarray(motors.r)
    inertia = D + np.diag(np.asarray(motors.J) / r**2)
    gain = r * np.asarray(motors.R) / np.asarray(motors.Km)
    return np.asarray(gain[:, None] * inertia, dtype=float)


def voltage_scale_matrix(value: Any, robot: Robot, motors: MotorBank, q: FloatArray) -> FloatArray:
    """``controller.voltage_scale`` as an n x n matrix [V s^2/rad or V s^2/m].

    Args:
        value: A number (``c I``), n numbers (a diagonal), an n x n matrix, or ``"model"``
            (:func:`model_voltage_scale` at ``q``).
        robot, motors: The nominal model.
        q: The configuration for ``"model"``.

    Raises:
        ConfigError: On a wrong shape, a non-finite entry, or a diagonal that is not positive.
    """
    n = robot.nv
    if isinstance(value, str):
        if value != "model":
            raise ConfigError(f"controller.voltage_scale: {value!r}; valid: a number, a list, "
                              "a matrix, or model")  # fmt: skip
        return model_voltage_scale(robot, motors, q)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"controller.voltage_scale: not a number, a list of {n} or an {n} x {n} matrix"
        ) from exc
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.shape == (n,):
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise ConfigError(
            f"controller.voltage_scale: shape {arr.shape} for {n} joints "
            f"({', '.join(robot.joint_names)}); give a number, {n} values or an {n} x {n} matrix"
        )
    if not np.all(np.isfinite(arr)):
        raise ConfigError("controller.voltage_scale: every entry must be finite")
    if not np.all(np.diag(arr) > 0):
        raise ConfigError(
            "controller.voltage_scale: its diagonal must be positive [V s^2/rad] (it turns each "
            "joint's acceleration into that joint's voltage)"
        )
    return arr
