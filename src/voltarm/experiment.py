"""From a validated YAML experiment to the objects it names, and a run of it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.analysis.posture import LIMIT_MARGIN, PostureCheck
from voltarm.analysis.report import StabilityReport
from voltarm.builders import (
    build_disturbances,
    build_motors,
    build_plant,
    build_robot,
    build_task,
    build_trajectory,
)
from voltarm.config import LoadedConfig
from voltarm.control import Controller, ControllerSetting, make_controller
from voltarm.control.design import AutoGains
from voltarm.control.design.baseline import BaselineGains
from voltarm.disturbances import Disturbance
from voltarm.errors import ConfigError, InverseKinematicsError, TrajectoryError
from voltarm.plants import LIMIT_TOLERANCE, ElectricArm
from voltarm.robot import Robot, Task
from voltarm.robot.reach import PathCheck, check_path, path_indices, ready_configurations
from voltarm.sim import SimResult, compute_ticks, simulate
from voltarm.sim.loop import SEGMENT_TICKS, ProgressFn, SegmentFn, TickFn
from voltarm.sim.recorder import record_row_bytes, state_signals
from voltarm.sim.step_size import StepChoice, plant_step
from voltarm.sim.timing import requested_substeps
from voltarm.trajectories import Trajectory, starting_at
from voltarm.uncertainty import Sensor

__all__ = [
    "Experiment",
    "build_disturbances",
    "build_motors",
    "build_plant",
    "build_robot",
    "build_task",
    "build_trajectory",
    "path_indices",
]

FloatArray = np.ndarray

#: ``outputs.record_every: auto`` keeps the record under this size.
RECORD_BUDGET_BYTES = 128_000_000
#: No record may be larger than this (refused before the run).
RECORD_MAX_BYTES = 4_000_000_000


def _follow_path(
    loaded: LoadedConfig, task: Task, trajectory: Trajectory, q0: FloatArray
) -> PathCheck | None:
    """The path followed by inverse kinematics from q0 (``monitor.check_path``), or None.

    Raises:
        TrajectoryError: Where the path is out of reach or too close to a singularity.
    """
    mon = loaded.config.monitor
    if not mon.check_path:
        return None
    times = np.linspace(0.0, loaded.config.duration, mon.path_samples + 1)
    points, _, _ = trajectory.evaluate(times)
    return check_path(task, times, points, q0, mon.singular_value_min)


def _path_scale(trajectory: Trajectory, duration: float) -> tuple[float, float, float]:
    """The desired path's bounding-box diagonal [m], largest speed [m/s] and acceleration
    [m/s^2] over the run (1000 samples)."""
    X, V, A = trajectory.evaluate(np.linspace(0.0, duration, 1001))
    size = float(np.linalg.norm(np.ptp(X, axis=0)))
    return size, float(np.max(np.linalg.norm(V, axis=1))), float(np.max(np.linalg.norm(A, axis=1)))


def _along(check: PathCheck | None) -> list[FloatArray]:
    return [] if check is None else [check.q[i] for i in path_indices(check)]


def _check_initial_limits(loaded: LoadedConfig, robot: Robot, q0: FloatArray) -> None:
    """Refuse an initial configuration outside the joint limits, naming the joint (the run
    would otherwise stop at its first period with "left its limits").

    Raises:
        ConfigError: Naming the joint, its value, its limits and where q0 came from.
    """
    init = loaded.config.robot.initial
    if init.q == "neutral":
        source = "the neutral configuration (robot.initial.q: neutral)"
    elif init.q is not None:
        source = "robot.initial.q"
    else:
        source = (
            "the inverse kinematics of the path's first point (robot.initial.ik_seed picks the "
            "branch, or give robot.initial.q)"
        )
    for j, value in zip(robot.joints, q0, strict=False):
        if not j.lower - LIMIT_TOLERANCE <= value <= j.upper + LIMIT_TOLERANCE:
            unit = "m" if j.kind == "prismatic" else "rad"
            raise ConfigError(
                f"robot.initial: joint {j.name!r} starts at {value:.6g} {unit}, outside its "
                f"limits [{j.lower:.6g}, {j.upper:.6g}] {unit}; q0 comes from {source} "
                "(monitor.joint_limits: false runs it anyway)"
            )


@dataclass
class _Start:
    """A starting configuration and what follows from it: the path (moved there when relative),
    the path check, the resolved controller parameters and the null-space motion."""

    q0: FloatArray
    trajectory: Trajectory
    path_check: PathCheck | None
    params: Any
    auto: AutoGains | BaselineGains | None
    motion: PostureCheck | None


def _start_from(
    loaded: LoadedConfig, robot: Robot, motors: MotorBank, task: Task, path: Trajectory,
    q0: FloatArray,
) -> _Start:  # fmt: skip
    """Follow the path from q0 and resolve the controller there (``gains: auto`` and, for a
    redundant arm, a posture that keeps the joints inside their limits).

    Raises:
        TrajectoryError: If the path is out of reach from q0 or too close to a singularity.
    """
    cfg = loaded.config
    trajectory = starting_at(path, robot.task_position(q0)) if cfg.trajectory.relative else path
    if task.kind == "pose" and cfg.task.orientation_rpy_deg is None:
        task.set_orientation(robot.task_rotation(q0))
    path_check = _follow_path(loaded, task, trajectory, q0)
    setting = ControllerSetting(
        robot, motors, task, cfg.sampling_period, q0, _along(path_check),
        _path_scale(trajectory, cfg.duration), cfg.uncertainty.sensor.delay_ticks, trajectory,
        cfg.duration,
    )  # fmt: skip
    resolved = loaded.controller.resolve(setting)
    params, auto, motion = resolved.params, resolved.auto, resolved.null_space_motion
    return _Start(np.asarray(q0, dtype=float), trajectory, path_check, params, auto, motion)


def _choose_start(
    loaded: LoadedConfig, robot: Robot, motors: MotorBank, task: Task, path: Trajectory,
    candidates: list[FloatArray], ready: bool,
) -> _Start:  # fmt: skip
    """The first candidate from which the whole path is reachable and (``ready``) the ideal
    null-space motion keeps :data:`LIMIT_MARGIN` from every limit; when the path is reachable
    but no null-space motion keeps that margin, the one that comes least close.

    Raises:
        TrajectoryError: The path is not reachable from a configuration the config gives.
        ConfigError: No ``ready`` candidate reaches the whole path.
    """
    refusals: list[str] = []
    near: list[_Start] = []
    for q0 in candidates:
        try:
            start = _start_from(loaded, robot, motors, task, path, q0)
        except TrajectoryError as exc:
            if not ready:
                raise
            refusals.append(str(exc))
            continue
        if ready and start.motion is not None and start.motion.margin < LIMIT_MARGIN:
            near.append(start)
            continue
        return start
    if near:
        best = max(near, key=lambda s: s.motion.margin if s.motion is not None else -np.inf)
        if task.kind == "pose" and loaded.config.task.orientation_rpy_deg is None:
            task.set_orientation(robot.task_rotation(best.q0))
        return best
    raise ConfigError(
        f"robot.initial: none of the {len(candidates)} most dexterous configurations "
        f"(q: ready) reaches the whole path inside the joint limits; from the best: "
        f"{refusals[0]}; give robot.initial.q, or a smaller path"
    )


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
    task: Task
    path_check: PathCheck | None = None
    sensor: Sensor | None = None
    controller_params: Any = None
    auto: AutoGains | BaselineGains | None = None
    step: StepChoice | None = None
    null_space_motion: PostureCheck | None = None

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
        arm, sensor = build_plant(loaded, robot, motors)
        T = cfg.sampling_period
        requested = requested_substeps(T, cfg.integration.step, cfg.integration.substeps)
        ticks = compute_ticks(cfg.duration, T)
        task = build_task(loaded, robot)
        trajectory = build_trajectory(cfg.trajectory)
        init = cfg.robot.initial
        ready = init.q == "ready" or (init.q is None and cfg.trajectory.relative)
        if ready:
            candidates = ready_configurations(task, seed=cfg.seed)
        else:
            candidates = [cls._initial_configuration(loaded, robot, task, trajectory)]
            if cfg.monitor.joint_limits:
                _check_initial_limits(loaded, robot, candidates[0])
        disturbances = build_disturbances(cfg.disturbance, robot.joint_names, cfg.seed)
        chosen = _choose_start(loaded, robot, motors, task, trajectory, candidates, ready)
        trajectory, path_check = chosen.trajectory, chosen.path_check
        params, auto, motion, q0 = chosen.params, chosen.auto, chosen.motion, chosen.q0
        controller = make_controller(cfg.controller.type, robot, motors, T, params, task)
        x0 = arm.initial_state(q0)
        step = plant_step(arm, x0, T, requested, ticks)
        return cls(
            loaded, robot, motors, arm, controller, trajectory, disturbances,
            x0, step.substeps, ticks, task, path_check, sensor, params, auto, step, motion,
        )  # fmt: skip

    def check(self) -> StabilityReport | None:
        """The check before the run (``voltarm check``): see :func:`voltarm.precheck.check`."""
        from voltarm.precheck import check

        return check(self)

    def resolved_config(self) -> dict[str, Any]:
        """The experiment as run: every default filled in, the gains as chosen."""
        cfg = self.loaded.config.model_dump(mode="json")
        params = (
            self.controller_params
            if self.controller_params is not None
            else (self.loaded.controller)
        )
        cfg["controller"] = {"type": self.loaded.config.controller.type}
        cfg["controller"].update(params.model_dump(mode="json"))
        if self.step is not None and self.step.auto:
            cfg["integration"]["substeps"] = self.step.substeps
        return dict(cfg)

    def robot_files(self) -> tuple[Path | None, dict[str, Any], tuple[Path, ...]]:
        """What a run folder's ``robot/`` keeps: the URDF when it is the user's (not an arm of
        example-robot-data), the motor table as a ``motors.yaml`` mapping, the mesh folders;
        the ``robot`` argument of :func:`voltarm.runs.write_run`."""
        from voltarm.actuators.dc_motor import PARAMETERS

        urdf = None if self.loaded.config.robot.name is not None else Path(self.robot.urdf_path)
        table = {p: np.asarray(getattr(self.motors, p)).tolist() for p in PARAMETERS}
        table["joints"] = list(self.motors.joint_names)
        return urdf, table, tuple(Path(d) for d in self.robot.package_dirs)

    @staticmethod
    def _initial_configuration(
        loaded: LoadedConfig, robot: Robot, task: Task, trajectory: Trajectory
    ) -> FloatArray:
        cfg = loaded.config
        init = cfg.robot.initial
        names = ", ".join(robot.joint_names)
        if init.q == "neutral":
            return robot.neutral()
        if isinstance(init.q, list):
            if len(init.q) != robot.nq:
                raise ConfigError(
                    f"robot.initial.q: {len(init.q)} values for {robot.nq} joints ({names})"
                )
            return np.array(init.q, dtype=float)
        seed = robot.neutral()
        if init.ik_seed is not None:
            if len(init.ik_seed) != robot.nq:
                raise ConfigError(
                    f"robot.initial.ik_seed: {len(init.ik_seed)} values for {robot.nq} joints "
                    f"({names})"
                )
            seed = np.array(init.ik_seed, dtype=float)
        x_start, _, _ = trajectory(0.0)
        try:
            if task.kind == "pose" and cfg.task.orientation_rpy_deg is not None:
                q0, err = task.solve(x_start, seed, tol=1e-10, max_iter=300)
                if err > 1e-6:
                    raise InverseKinematicsError(f"pose residual {err:.3g}")
                return q0
            return Task(robot).inverse_kinematics(x_start, seed)
        except InverseKinematicsError as exc:
            raise ConfigError(
                f"robot.initial: the path's first point is not reachable: {exc}"
            ) from exc

    def record_plan(self) -> tuple[int, int, int]:
        """``(record_every, bytes of the record kept, bytes of the full record)``.

        Raises:
            ConfigError: If the record kept would exceed :data:`RECORD_MAX_BYTES`.
        """
        every = self.loaded.config.outputs.record_every
        n = self.robot.nv
        extra = len(state_signals(self.arm.state_blocks))  # temperature, bristle
        lumped = callable(getattr(self.controller, "lumped_law", None))  # psi: n more
        full = self.ticks * record_row_bytes(n, self.controller.telemetry, extra + lumped)
        r = max(1, -(-full // RECORD_BUDGET_BYTES)) if every == "auto" else int(every)
        kept = -(-self.ticks // r) * (full // max(1, self.ticks))
        if kept > RECORD_MAX_BYTES:
            raise ConfigError(
                f"outputs.record_every: the record would take {kept / 1e9:.3g} GB "
                f"({self.ticks} ticks, every {r}-th kept), more than the "
                f"{RECORD_MAX_BYTES / 1e9:g} GB allowed; keep fewer ticks (a larger "
                "outputs.record_every, or auto) or run shorter"
            )
        return r, kept, full

    def run(
        self,
        progress: ProgressFn | None = None,
        on_tick: TickFn | None = None,
        on_tick_every: int = 1,
        on_segment: SegmentFn | None = None,
        segment_ticks: int | None = None,
    ) -> SimResult:
        """Simulate the experiment (``on_segment``, ``segment_ticks``: see
        :func:`~voltarm.sim.simulate`; the record does not depend on the segment size).

        Raises:
            SimulationError: If the run stops early; ``.result`` holds the partial record.
        """
        cfg = self.loaded.config
        meta: dict[str, Any] = {
            "experiment": self.loaded.name,
            "config_file": str(self.loaded.path),
            "urdf": str(self.robot.urdf_path),
            "locked_joints": self.robot.locked_joints,
            "seed": cfg.seed,
            "task": {"type": self.task.kind, "axes": self.task.axes, "labels": self.task.labels},
            "joint_units": ["m" if j.kind == "prismatic" else "rad" for j in self.robot.joints],
            "monitor": {
                key: getattr(cfg.monitor, key)
                for key in (
                    "saturation_max",
                    "settle_time",
                    "error_max_ratio",
                    "error_min",
                    "orientation_error_max",
                )
            },
        }
        if cfg.monitor.max_winding_temperature is not None:
            meta["monitor"]["max_winding_temperature"] = cfg.monitor.max_winding_temperature
        if self.auto is not None:
            meta["gains"] = self.auto.as_dict()
        if self.step is not None:
            meta["integration"] = self.step.as_dict()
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
            singular_value_min=cfg.monitor.singular_value_min,
            sensor=self.sensor,
            progress=progress,
            on_tick=on_tick,
            on_tick_every=on_tick_every,
            meta=meta,
            record_every=self.record_plan()[0],
            on_segment=on_segment,
            segment_ticks=SEGMENT_TICKS if segment_ticks is None else segment_ticks,
        )
