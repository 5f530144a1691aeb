"""From the sections of a validated experiment to the objects they name: the robot, the
motors, the plant with its uncertainty and sensor, the task, the path, the disturbances."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin

from voltarm.actuators import MotorBank
from voltarm.config import LoadedConfig
from voltarm.config.motors import motor_bank
from voltarm.config.schema import (
    CircleSection,
    DisturbanceSection,
    LineSection,
    NoiseSection,
    PointToPointSection,
    PulseTrainSection,
    SineSection,
    StepSection,
    TrajectorySection,
    WaypointsSection,
)
from voltarm.disturbances import Disturbance, Noise, PulseTrain, Sine, Step
from voltarm.errors import BackendError, ConfigError, TaskError, TrajectoryError
from voltarm.plants import ElectricArm, electric_arm
from voltarm.robot import Robot, Task
from voltarm.trajectories import Circle, Line, PointToPoint, Trajectory, Waypoints
from voltarm.uncertainty import Sensor, joint_values, perturbed_motors, perturbed_rigid_body

FloatArray = np.ndarray


def build_robot(loaded: LoadedConfig) -> Robot:
    """The arm of the ``robot`` section."""
    sec = loaded.config.robot
    locked = dict(sec.locked_joints)
    if sec.name is not None:
        return Robot.from_example_robot_data(sec.name, sec.end_effector, locked or None)
    assert sec.urdf is not None and sec.end_effector is not None
    return Robot.from_urdf(sec.urdf, sec.end_effector, locked, package_dirs=sec.package_dirs)


def build_motors(loaded: LoadedConfig, robot: Robot) -> MotorBank:
    """The motor bank of the ``motors`` section: a file, an inline table (a partial one on top
    of its file's or of the default motors), or (no section) the reference motor with gears
    sized from the URDF's effort limits (:func:`voltarm.config.motors.motor_bank`)."""
    efforts = [j.effort for j in robot.joints]
    return motor_bank(loaded.config.motors, robot.joint_names, efforts)


def build_plant(
    loaded: LoadedConfig, robot: Robot, motors: MotorBank
) -> tuple[ElectricArm, Sensor | None]:
    """The plant of the ``uncertainty`` section: the nominal robot and motors made to differ
    (payload, masses, motor parameters, friction), and the sensor between plant and controller.
    The controller keeps the nominal ``robot`` and ``motors``."""
    unc = loaded.config.uncertainty
    rigid = None
    if unc.payload_mass > 0 or unc.link_mass_scale != 1.0:
        rigid = perturbed_rigid_body(robot, unc.payload_mass, unc.link_mass_scale)
    plant_motors = perturbed_motors(motors, unc.motor_scale) if unc.motor_scale else motors
    plant_motors = _with_overheating_stop(loaded, plant_motors)
    viscous = joint_values(unc.viscous_friction, robot.joint_names, "viscous_friction")
    coulomb = joint_values(unc.coulomb_friction, robot.joint_names, "coulomb_friction")
    try:
        arm = electric_arm(robot, plant_motors, backend=loaded.config.integration.backend,
                           rigid_body=rigid, viscous=viscous, coulomb=coulomb)  # fmt: skip
    except BackendError as exc:
        raise BackendError(f"integration.backend: {exc}", joint=exc.joint) from exc
    s = unc.sensor
    sensor = Sensor(robot.nv, s.noise_q, s.noise_qd, s.quantization, s.delay_ticks,
                    seed=loaded.config.seed + 7)  # fmt: skip
    return arm, (None if sensor.ideal else sensor)


def _with_overheating_stop(loaded: LoadedConfig, motors: MotorBank) -> MotorBank:
    """The motors with ``monitor.max_winding_temperature`` as the temperature that stops the
    run (``overheating: stop``).

    Raises:
        ConfigError: If the monitor has the temperature but the motors do not heat.
    """
    mon = loaded.config.monitor
    if mon.max_winding_temperature is None:
        return motors
    if motors.thermal is None:
        raise ConfigError("monitor.max_winding_temperature: the motors have no thermal model; "
                          "give motors.thermal (or leave the temperature out)")  # fmt: skip
    if mon.overheating != "stop":
        return motors
    thermal = dataclasses.replace(motors.thermal, stop_above=mon.max_winding_temperature)
    return dataclasses.replace(motors, thermal=thermal)


def build_task(loaded: LoadedConfig, robot: Robot) -> Task:
    """The tracked coordinates of the ``task`` section (orientation fixed later for a pose)."""
    sec = loaded.config.task
    try:
        task = Task(robot, sec.type, sec.axes)
    except TaskError as exc:
        raise ConfigError(f"task.{exc.field}: {exc.value!r}; {exc.hint}") from exc
    if sec.orientation_rpy_deg is not None:
        task.set_orientation(pin.rpy.rpyToMatrix(*np.radians(sec.orientation_rpy_deg)))
    return task


def build_trajectory(sec: TrajectorySection) -> Trajectory:
    """The desired path of the ``trajectory`` section."""
    try:
        if isinstance(sec, CircleSection):
            return Circle(
                sec.center, sec.radius, sec.period, sec.plane, np.radians(sec.phase_deg),
                sec.direction,
            )  # fmt: skip
        if isinstance(sec, LineSection):
            return Line(sec.start, sec.end, sec.duration, sec.start_time)
        if isinstance(sec, PointToPointSection):
            return PointToPoint(sec.points, sec.segment_duration, sec.dwell, sec.start_time)
        if isinstance(sec, WaypointsSection):
            return Waypoints(sec.points, sec.times)
    except TrajectoryError as exc:
        raise ConfigError(f"trajectory: {exc}") from exc
    raise ConfigError(f"trajectory: unsupported type {type(sec).__name__}")  # pragma: no cover


def build_disturbances(
    sections: list[DisturbanceSection], joint_names: list[str], seed: int
) -> list[Disturbance]:
    """The disturbances of the ``disturbance`` list."""
    out: list[Disturbance] = []
    n = len(joint_names)
    for i, sec in enumerate(sections):
        where = f"disturbance[{i}]"
        if sec.motors == "all":
            motors = None
        else:
            unknown = [m for m in sec.motors if m not in joint_names]
            if unknown:
                raise ConfigError(
                    f"{where}.motors: unknown joint {unknown[0]!r}; "
                    f"valid: all, or a list of {', '.join(joint_names)}"
                )
            motors = [joint_names.index(m) for m in sec.motors]
        k = n if motors is None else len(motors)
        amp = np.asarray(sec.amplitude, dtype=float)
        if amp.ndim == 1 and amp.size != k:
            raise ConfigError(f"{where}.amplitude: {amp.size} values for {k} motors")
        amplitude: Any = sec.amplitude
        try:
            if isinstance(sec, PulseTrainSection):
                out.append(PulseTrain(n, sec.period, amplitude, sec.delay, sec.width, motors))
            elif isinstance(sec, StepSection):
                out.append(Step(n, amplitude, sec.time, motors))
            elif isinstance(sec, SineSection):
                out.append(Sine(n, amplitude, sec.frequency, sec.phase, motors))
            elif isinstance(sec, NoiseSection):
                noise_seed = seed + 1000 * (i + 1) if sec.seed is None else sec.seed
                out.append(Noise(n, amplitude, noise_seed, motors))
        except ValueError as exc:
            raise ConfigError(f"{where}: {exc}") from exc
    return out
