"""From a validated YAML experiment to the objects it names, and a run of it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.config import LoadedConfig
from voltarm.config.schema import (
    CircleSection,
    DisturbanceSection,
    LineSection,
    MotorTable,
    NoiseSection,
    PointToPointSection,
    PulseTrainSection,
    SineSection,
    StepSection,
    TrajectorySection,
    WaypointsSection,
)
from voltarm.control import Controller, make_controller
from voltarm.disturbances import Disturbance, Noise, PulseTrain, Sine, Step
from voltarm.errors import ConfigError, InverseKinematicsError, TrajectoryError
from voltarm.plant import ElectricArm
from voltarm.robot import Robot
from voltarm.sim import SimResult, compute_substeps, compute_ticks, simulate
from voltarm.sim.loop import ProgressFn, TickFn
from voltarm.trajectories import Circle, Line, PointToPoint, Trajectory, Waypoints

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
    """The motor bank of the ``motors`` section (a file or an inline table)."""
    motors = loaded.config.motors
    if isinstance(motors, MotorTable):
        return MotorBank.from_mapping(motors.model_dump(), robot.joint_names, source="motors")
    return MotorBank.from_yaml(motors, robot.joint_names)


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


@dataclass
class Experiment:
    """Everything a run needs, built from a :class:`LoadedConfig`.

    Use :meth:`build`; then :meth:`run`.
    """

    loaded: LoadedConfig
    robot: Robot
    motors: MotorBank
    arm: ElectricArm
    controller: Controller
    trajectory: Trajectory
    disturbances: list[Disturbance]
    x0: FloatArray
    substeps: int
    ticks: int

    @classmethod
    def build(cls, loaded: LoadedConfig) -> Experiment:
        """Build the robot, motors, plant, controller, path and disturbances; check the timing
        and find the initial state.

        Raises:
            VoltarmError: Any error of the parts, with the section it comes from.
        """
        cfg = loaded.config
        robot = build_robot(loaded)
        motors = build_motors(loaded, robot)
        arm = ElectricArm(robot, motors)
        T = cfg.sampling_period
        integ = cfg.integration
        if integ.substeps is not None and integ.step is not None:
            raise ConfigError("integration: give substeps or step, not both")
        substeps = compute_substeps(
            T, plant_step=integ.step, substeps=None if integ.step else (integ.substeps or 4)
        )
        ticks = compute_ticks(cfg.duration, T)
        trajectory = build_trajectory(cfg.trajectory)
        disturbances = build_disturbances(cfg.disturbance, robot.joint_names, cfg.seed)
        controller = make_controller(cfg.controller.type, robot, motors, T, loaded.controller)
        x0 = cls._initial_state(loaded, robot, arm, trajectory)
        return cls(
            loaded, robot, motors, arm, controller, trajectory, disturbances, x0, substeps, ticks
        )

    @staticmethod
    def _initial_state(
        loaded: LoadedConfig, robot: Robot, arm: ElectricArm, trajectory: Trajectory
    ) -> FloatArray:
        init = loaded.config.robot.initial
        if init.q is not None:
            if len(init.q) != robot.nq:
                raise ConfigError(
                    f"robot.initial.q: {len(init.q)} values for {robot.nq} joints "
                    f"({', '.join(robot.joint_names)})"
                )
            return arm.initial_state(np.array(init.q))
        seed = None
        if init.ik_seed is not None:
            if len(init.ik_seed) != robot.nq:
                raise ConfigError(
                    f"robot.initial.ik_seed: {len(init.ik_seed)} values for {robot.nq} joints"
                )
            seed = np.array(init.ik_seed)
        x_start, _, _ = trajectory(0.0)
        try:
            q0 = robot.inverse_kinematics(x_start, seed)
        except InverseKinematicsError as exc:
            raise ConfigError(
                f"robot.initial: the path's first point is not reachable: {exc}"
            ) from exc
        return arm.initial_state(q0)

    def run(
        self,
        progress: ProgressFn | None = None,
        on_tick: TickFn | None = None,
        on_tick_every: int = 1,
    ) -> SimResult:
        """Simulate the experiment.

        Raises:
            SimulationError: If the run stops early; ``.result`` holds the partial record.
        """
        cfg = self.loaded.config
        meta = {
            "experiment": self.loaded.name,
            "config_file": str(self.loaded.path),
            "urdf": str(self.robot.urdf_path),
            "locked_joints": self.robot.locked_joints,
            "seed": cfg.seed,
        }
        return simulate(
            self.arm,
            self.controller,
            self.trajectory,
            self.disturbances,
            duration=cfg.duration,
            sampling_period=cfg.sampling_period,
            substeps=self.substeps,
            x0=self.x0,
            check_joint_limits=cfg.monitor.joint_limits,
            progress=progress,
            on_tick=on_tick,
            on_tick_every=on_tick_every,
            meta=meta,
        )
