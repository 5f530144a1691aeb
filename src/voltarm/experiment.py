"""From a validated YAML experiment to the objects it names, and a run of it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from voltarm.actuators import MotorBank
from voltarm.actuators.dc_motor import PARAMETERS
from voltarm.analysis.assess import CheckInputs, SensorModel, StabilityReport, assess
from voltarm.analysis.loop_model import LoopGains
from voltarm.analysis.posture import LIMIT_MARGIN
from voltarm.analysis.rehearsal import rehearse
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
from voltarm.control.design import AutoGains, resolve_gains
from voltarm.control.fuzzy_task_space import FuzzyTaskSpaceController, FuzzyTaskSpaceParams
from voltarm.control.null_space import keep_null_space_inside
from voltarm.disturbances import Disturbance, Noise, PulseTrain, Sine, Step
from voltarm.errors import (
    BackendError,
    ConfigError,
    InverseKinematicsError,
    TaskError,
    TimingError,
    TrajectoryError,
)
from voltarm.plants import LIMIT_TOLERANCE, ElectricArm
from voltarm.robot import Robot, Task
from voltarm.robot.reach import PathCheck, check_path, ready_configurations
from voltarm.sim import SimResult, compute_substeps, compute_ticks, simulate
from voltarm.sim.loop import SEGMENT_TICKS, ProgressFn, SegmentFn, TickFn, record_row_bytes
from voltarm.sim.step_size import StepChoice, choose_step
from voltarm.trajectories import Circle, Line, PointToPoint, Trajectory, Waypoints, starting_at
from voltarm.uncertainty import Sensor, joint_values, perturbed_motors, perturbed_rigid_body

FloatArray = np.ndarray

#: ``outputs.record_every: auto`` keeps the record under this size.
RECORD_BUDGET_BYTES = 128_000_000
#: The most RK4 steps a run may take (ticks x substeps), refused before the run.
MAX_PLANT_STEPS = 5_000_000_000
#: No record may be larger than this (refused before the run).
RECORD_MAX_BYTES = 4_000_000_000


def build_robot(loaded: LoadedConfig) -> Robot:
    """The arm of the ``robot`` section."""
    sec = loaded.config.robot
    locked = dict(sec.locked_joints)
    if sec.name is not None:
        return Robot.from_example_robot_data(sec.name, sec.end_effector, locked or None)
    assert sec.urdf is not None and sec.end_effector is not None
    return Robot.from_urdf(sec.urdf, sec.end_effector, locked, package_dirs=sec.package_dirs)


def build_motors(loaded: LoadedConfig, robot: Robot) -> MotorBank:
    """The motor bank of the ``motors`` section: a file, an inline table, or (no section) the
    reference motor with gears sized from the URDF's effort limits
    (:meth:`MotorBank.for_effort_limits`)."""
    motors = loaded.config.motors
    if motors is None:
        return MotorBank.for_effort_limits(robot.joint_names, [j.effort for j in robot.joints])
    if isinstance(motors, MotorTable):
        given = {k: v for k, v in motors.model_dump().items() if k != "file" and v is not None}
        if motors.file is None and len(given) == len(PARAMETERS):
            return MotorBank.from_mapping(given, robot.joint_names, source="motors")
        # a partial table: its entries on top of the file's, or of the default motors
        base = (
            MotorBank.from_yaml(motors.file, robot.joint_names)
            if motors.file is not None
            else MotorBank.for_effort_limits(robot.joint_names, [j.effort for j in robot.joints])
        )
        table: dict[str, Any] = {p: getattr(base, p).tolist() for p in PARAMETERS}
        table.update(given)
        return MotorBank.from_mapping(table, robot.joint_names, source="motors")
    return MotorBank.from_yaml(motors, robot.joint_names)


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
    viscous = joint_values(unc.viscous_friction, robot.joint_names, "viscous_friction")
    coulomb = joint_values(unc.coulomb_friction, robot.joint_names, "coulomb_friction")
    try:
        arm = ElectricArm(robot, plant_motors, backend=loaded.config.integration.backend,
                          rigid_body=rigid, viscous=viscous, coulomb=coulomb)  # fmt: skip
    except BackendError as exc:
        raise BackendError(f"integration.backend: {exc}", joint=exc.joint) from exc
    s = unc.sensor
    sensor = Sensor(robot.nv, s.noise_q, s.noise_qd, s.quantization, s.delay_ticks,
                    seed=loaded.config.seed + 7)  # fmt: skip
    return arm, (None if sensor.ideal else sensor)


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


def _path_indices(check: PathCheck, count: int = 16) -> list[int]:
    """Up to ``count`` instants evenly along the checked path (not the first), without the ones
    whose configuration repeats an earlier one (a closed path comes back to its start)."""
    n = len(check.times)
    if n < 2:
        return []
    picked: list[int] = []
    for i in sorted({round(i) for i in np.linspace(0, n - 1, count + 1)[1:]}):
        seen = [check.q[0], *(check.q[j] for j in picked)]
        if all(np.max(np.abs(check.q[i] - q)) > 1e-6 for q in seen):
            picked.append(i)
    return picked


def _path_scale(trajectory: Trajectory, duration: float) -> tuple[float, float, float]:
    """The desired path's bounding-box diagonal [m], largest speed [m/s] and acceleration
    [m/s^2] over the run (1000 samples)."""
    X, V, A = trajectory.evaluate(np.linspace(0.0, duration, 1001))
    size = float(np.linalg.norm(np.ptp(X, axis=0)))
    return size, float(np.max(np.linalg.norm(V, axis=1))), float(np.max(np.linalg.norm(A, axis=1)))


def _along(check: PathCheck | None) -> list[FloatArray]:
    return [] if check is None else [check.q[i] for i in _path_indices(check)]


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


def _requested_substeps(loaded: LoadedConfig) -> int | None:
    """The configured RK4 steps per period (``integration.step`` or ``substeps``), or None for
    ``substeps: auto``.

    Raises:
        TimingError: If the step does not divide the sampling period.
    """
    integ = loaded.config.integration
    T = loaded.config.sampling_period
    if integ.step is not None:
        return compute_substeps(T, plant_step=integ.step)
    if integ.substeps == "auto":
        return None
    return compute_substeps(T, substeps=integ.substeps)


def _plant_step(
    arm: ElectricArm, x0: FloatArray, T: float, requested: int | None, ticks: int
) -> StepChoice:
    """The plant's RK4 step for the run (:func:`voltarm.sim.step_size.choose_step`).

    Raises:
        ConfigError: If the configured step is unstable for the plant.
        TimingError: If the run would take more than :data:`MAX_PLANT_STEPS` RK4 steps.
    """
    electric = arm.electric
    tau_e = np.asarray(electric.inductance) / np.asarray(electric.resistance)
    step = choose_step(arm, x0, T, requested, electric.joint_names, tau_e)
    if ticks * step.substeps > MAX_PLANT_STEPS:
        raise TimingError(
            f"{ticks} ticks x {step.substeps} RK4 substeps = {ticks * step.substeps:.3g} plant "
            f"steps, more than the {MAX_PLANT_STEPS:.3g} a run may take; use a shorter duration"
            + ("" if requested is not None else " (substeps: auto chose them for the motors)")
        )
    return step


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
    auto: AutoGains | None = None
    step: StepChoice | None = None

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
        requested = _requested_substeps(loaded)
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
        path = trajectory
        refusals: list[str] = []
        disturbances = build_disturbances(cfg.disturbance, robot.joint_names, cfg.seed)
        for number, q0 in enumerate(candidates):
            trajectory = (
                starting_at(path, robot.task_position(q0)) if cfg.trajectory.relative else path
            )
            if task.kind == "pose" and cfg.task.orientation_rpy_deg is None:
                task.set_orientation(robot.task_rotation(q0))
            try:
                path_check = _follow_path(loaded, task, trajectory, q0)
            except TrajectoryError as exc:
                if not ready:
                    raise
                refusals.append(str(exc))
                continue
            params, auto = loaded.controller, None
            if isinstance(params, FuzzyTaskSpaceParams):
                params, auto = resolve_gains(
                    params, robot, motors, task, T, q0, _along(path_check),
                    _path_scale(trajectory, cfg.duration), cfg.uncertainty.sensor.delay_ticks,
                )  # fmt: skip
                if auto is not None and task.m < robot.nv:
                    params, auto, margin = keep_null_space_inside(
                        params, auto, robot, motors, task, trajectory, T, q0, cfg.duration,
                        cfg.uncertainty.sensor.delay_ticks,
                    )  # fmt: skip
                    if ready and margin < LIMIT_MARGIN and number + 1 < len(candidates):
                        refusals.append(
                            f"its null-space motion comes to {100 * margin:.1f} % of a joint's "
                            "range from a limit"
                        )
                        continue
            break
        else:
            raise ConfigError(
                f"robot.initial: none of the {len(candidates)} most dexterous configurations "
                f"(q: ready) reaches the whole path inside the joint limits; from the best: "
                f"{refusals[0]}; give robot.initial.q, or a smaller path"
            )
        controller = make_controller(cfg.controller.type, robot, motors, T, params, task)
        x0 = arm.initial_state(q0)
        step = _plant_step(arm, x0, T, requested, ticks)
        return cls(
            loaded, robot, motors, arm, controller, trajectory, disturbances,
            x0, step.substeps, ticks, task, path_check, sensor, params, auto, step,
        )  # fmt: skip

    def check(self) -> StabilityReport | None:
        """The check before the run (``voltarm check``, :mod:`voltarm.analysis.assess`) for the
        paper's controller: the linearised loop at the start and along the path with the
        sensor's delay, a rehearsal of the first second on the nominal model, the premise the
        estimator learns there, noise, the null space, the integrator; None for a controller
        the check does not cover."""
        if not isinstance(self.controller, FuzzyTaskSpaceController):
            return None
        cfg = self.loaded.config
        T = cfg.sampling_period
        q0 = self.x0[: self.robot.nq]
        qs: list[FloatArray] = [q0]
        times: list[float | None] = [None]
        if self.path_check is not None:
            for i in _path_indices(self.path_check):
                qs.append(self.path_check.q[i])
                times.append(float(self.path_check.times[i]))
        s = cfg.uncertainty.sensor
        gains = LoopGains.of(self.controller, delay=s.delay_ticks)
        nominal = ElectricArm(self.robot, self.motors, backend=cfg.integration.backend)
        tau_e = np.asarray(self.motors.L) / np.asarray(self.motors.R)
        nominal_step = choose_step(nominal, self.x0, T, None, self.robot.joint_names, tau_e)
        rehearsal = rehearse(
            nominal, self.controller, self.trajectory, self.disturbances, self.x0, T,
            max(self.substeps, nominal_step.substeps), cfg.duration, s.delay_ticks,
            cfg.monitor.settle_time,
        )  # fmt: skip
        ns = self.controller.params.null_space
        inputs = CheckInputs(
            robot=self.robot, motors=self.motors, task=self.task, T=T, gains=gains,
            configurations=qs, times=times, auto=self.auto is not None,
            sensor=SensorModel(s.noise_q, s.noise_qd, s.quantization, s.delay_ticks),
            duration=cfg.duration, rehearsal=rehearsal,
            rule_bits=self.controller.estimator.rule_bits, tau_e=tau_e,
            trajectory=self.trajectory,
            posture=None if ns.posture is None else np.asarray(ns.posture, dtype=float),
            check_limits=cfg.monitor.joint_limits,
            integrator=None if self.step is None else (self.step.describe(), self.step.as_dict()),
            not_modelled=self._not_modelled(rehearsal.horizon),
            saturation_max=cfg.monitor.saturation_max,
        )  # fmt: skip
        return assess(inputs)

    def _not_modelled(self, horizon: float) -> tuple[str, ...]:
        """What this experiment has that the check does not model."""
        cfg = self.loaded.config
        unc = cfg.uncertainty
        out = [
            "the motion's Coriolis and back-EMF terms (the loop is linearised at rest at each "
            "configuration)",
            f"saturation and the estimator's learning after the first {horizon:g} s, beyond "
            "their trend",
        ]
        plant = []
        if unc.payload_mass > 0:
            plant.append(f"a payload of {unc.payload_mass:g} kg")
        if unc.link_mass_scale != 1.0:
            plant.append(f"link masses x {unc.link_mass_scale:g}")
        if unc.motor_scale:
            plant.append("motor parameters " + ", ".join(
                f"{k} x {v:g}" for k, v in unc.motor_scale.items()))  # fmt: skip
        if np.any(np.asarray(unc.viscous_friction if not isinstance(unc.viscous_friction, dict)
                             else list(unc.viscous_friction.values()), dtype=float)):  # fmt: skip
            plant.append("viscous friction")
        if np.any(np.asarray(unc.coulomb_friction if not isinstance(unc.coulomb_friction, dict)
                             else list(unc.coulomb_friction.values()), dtype=float)):  # fmt: skip
            plant.append("Coulomb friction")
        if plant:
            out.append("the plant's uncertainty (" + ", ".join(plant) + "): the check uses the "
                       "controller's nominal model")  # fmt: skip
        s = unc.sensor
        if s.quantization > 0:
            out.append("quantisation as the deterministic error it is (taken as white noise of "
                       "Q/sqrt(12))")  # fmt: skip
        if s.noise_q > 0 or s.noise_qd > 0:
            out.append("noise beyond its linear steady-state effect and drift")
        if self.disturbances:
            out.append(f"the disturbance voltages after the first {horizon:g} s")
        if cfg.monitor.check_path:
            out.append(f"joint limits and singularities between the {cfg.monitor.path_samples} "
                       "instants of the path check")  # fmt: skip
        else:
            out.append("joint limits and singularities along the path (monitor.check_path: off)")
        return tuple(out)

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
        full = self.ticks * record_row_bytes(self.robot.nv, self.controller.telemetry)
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
