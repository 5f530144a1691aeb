"""The typed schema of a YAML experiment.

Every section is a frozen pydantic model that refuses unknown keys. Units are SI and stated next
to each field. The ``controller`` section is validated in a second stage against the parameter
model of the registered controller its ``type`` names (see :mod:`voltarm.control.base`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    ConfigDict,
    Field,
    NonNegativeFloat,
    PositiveFloat,
    PositiveInt,
    model_validator,
)

from voltarm.uncertainty import DelayTicks, LinkMassScale, PayloadMass, Quantization, SensorNoise
from voltarm.validation import StrictModel

#: A random seed: numpy takes whole numbers in [0, 2^63).
Seed = Annotated[int, Field(ge=0, lt=2**63 - 10**6)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Scalars = float | list[float]
PerJoint = float | list[float] | dict[str, float]


class RelativeToConfig:
    """The mark of a key that holds a file or folder: before validation the loader expands its
    ``~`` and makes it absolute against the config file's folder
    (:mod:`voltarm.config.config_paths` finds the marked keys)."""

    def __repr__(self) -> str:
        return "RelativeToConfig()"


#: A path in a config file: ``~`` expanded, relative to the config file's folder.
ConfigPath = Annotated[Path, RelativeToConfig()]


class Section(StrictModel):
    """Base of every section: unknown keys are errors, values are frozen, numbers finite and
    never booleans (:class:`voltarm.validation.StrictModel`)."""


# --- robot and motors -----------------------------------------------------------------------


class InitialState(Section):
    """The state at t = 0: at rest, currents zero.

    ``q`` gives the joint positions directly (or ``neutral``: the URDF's neutral configuration,
    moved inside the limits; or ``ready``: a well-conditioned configuration found by
    :func:`voltarm.robot.reach.ready_configurations`, away from the joint limits, from which the
    whole relative path is reachable); otherwise they come from inverse kinematics of the path's
    first point, started from ``ik_seed`` (which picks the branch, e.g. the SCARA's elbow ``q2 >
    0``) or from the neutral configuration. With a relative trajectory (which starts where the
    tool is), the default is ``ready``.
    """

    q: list[float] | Literal["neutral", "ready"] | None = None  # [rad, m]
    ik_seed: list[float] | None = None  # [rad, m]

    @model_validator(mode="after")
    def _one(self) -> InitialState:
        if self.q is not None and self.ik_seed is not None:
            raise ValueError("give either q or ik_seed, not both")
        return self


class RobotSection(Section):
    """Which arm: a URDF file (relative to the config file) or an example-robot-data name."""

    urdf: ConfigPath | None = None
    name: str | None = None
    package_dirs: list[ConfigPath] = []
    end_effector: str | None = None
    locked_joints: dict[str, float] = {}  # [rad, m]
    initial: InitialState = InitialState()

    @model_validator(mode="after")
    def _source(self) -> RobotSection:
        if (self.urdf is None) == (self.name is None):
            raise ValueError(
                "give exactly one of urdf (a file) and name (an example-robot-data arm)"
            )
        if self.urdf is not None and self.end_effector is None:
            raise ValueError("end_effector is required with urdf")
        return self


class ThermalSection(Section):
    """The windings' heating, with the keys of MuJoCo ``dcmotor``'s ``thermal``; each a scalar,
    one value per joint, or a mapping joint -> value. The winding temperature becomes a plant
    state (recorded as ``temperature`` [°C]): ``C dT/dt = R(T) I^2 - (T - ambient) /
    resistance``, and ``R(T) = R (1 + tempcoef (T - reftemp))`` is the armature's resistance.
    Two of ``resistance``, ``capacitance``, ``timeconst`` are needed (a catalogue ``motor``'s
    datasheet gives ``resistance`` and ``timeconst``); the winding starts at ``ambient``. Two of
    ``housing_resistance``, ``housing_capacitance``, ``housing_timeconst`` add a second node, the
    housing (state ``housing_temperature``, starting at ambient): the winding then loses its heat
    to the housing through ``resistance`` and the housing to ambient through
    ``housing_resistance``; ``nodes: 2`` takes both nodes from a catalogue motor's datasheet."""

    resistance: PerJoint | None = None  # [K/W] winding to ambient (to the housing with two)
    capacitance: PerJoint | None = None  # [J/K]
    timeconst: PerJoint | None = None  # [s] = resistance x capacitance
    tempcoef: PerJoint | None = None  # [1/K], default 0.0039 (copper)
    reftemp: PerJoint | None = None  # [°C] where R holds, default 25
    ambient: PerJoint | None = None  # [°C], default 25
    housing_resistance: PerJoint | None = None  # [K/W] housing to ambient: a second node
    housing_capacitance: PerJoint | None = None  # [J/K]
    housing_timeconst: PerJoint | None = None  # [s] = housing_resistance x capacitance
    nodes: Literal[1, 2] = 1  # a catalogue motor's datasheet as one node or two


class SaturationSection(Section):
    """The limits the drive enforces, with the keys of MuJoCo ``dcmotor``'s ``saturation``
    (each a scalar, one value per joint, or a mapping; left out: no limit): ``torque`` bounds
    the motor's torque ``Km I``, ``current`` the armature current (the drive lowers its voltage
    so that the current does not rise past it), ``current_rate`` its rate of change."""

    torque: PerJoint | None = None  # [N m] at the motor shaft
    current: PerJoint | None = None  # [A]
    current_rate: PerJoint | None = None  # [A/s]


class CoggingSection(Section):
    """The motors' cogging torque, with the keys of MuJoCo ``dcmotor``'s ``cogging`` (each a
    scalar, one value per joint, or a mapping): ``amplitude sin(poles theta + phase)`` at the
    motor shaft, ``theta = q / r`` the motor's angle; the joint sees it divided by ``r``."""

    amplitude: PerJoint  # [N m] at the motor shaft
    poles: PerJoint  # [-] periods per motor revolution
    phase: PerJoint = 0.0  # [rad]


class LugreSection(Section):
    """LuGre friction at each motor shaft, with the keys of MuJoCo ``dcmotor``'s ``lugre``
    (each a scalar, one value per joint, or a mapping). The bristle deflection ``z`` [rad]
    becomes a plant state: ``F = stiffness z + damping dz/dt``, ``dz/dt = w - stiffness |w| z /
    g(w)``, ``g(w) = coulomb + (static - coulomb) exp(-(w / stribeck)^2)``, ``w`` the motor's
    speed; the joint sees ``F / r``. ``static`` defaults to ``coulomb`` (no Stribeck dip);
    ``stribeck`` is then not needed. The bristles start relaxed."""

    stiffness: PerJoint  # [N m/rad] sigma0
    damping: PerJoint = 0.0  # [N m s/rad] sigma1
    coulomb: PerJoint  # [N m]
    static: PerJoint | None = None  # [N m], at least coulomb
    stribeck: PerJoint | None = None  # [rad/s]


class MotorTable(Section):
    """A motor table inline; each entry a scalar (every joint), one value per active joint, or a
    mapping joint name -> value.

    A partial table overrides the entries it gives on top of ``file`` (a motor table YAML,
    relative to the config file), of the catalogue motors ``motor`` names (their datasheets
    converted, docs/model.md; the gear ``r`` is then required), or, without either, of the
    default motors of the arm (the reference motor, gears sized from the effort limits):
    ``--set motors.r=0.01`` changes the gears only, whether ``motors:`` named a file or was left
    out. ``thermal``, ``saturation``, ``cogging`` and ``lugre`` add the windings' heating, the
    drive's limits, the cogging torque and LuGre friction.
    """

    file: ConfigPath | None = None
    R: PerJoint | None = None  # [ohm]
    L: PerJoint | None = None  # [H]
    Kb: PerJoint | None = None  # [V s/rad]
    Km: PerJoint | None = None  # [N m/A]
    J: PerJoint | None = None  # [kg m^2]
    B: PerJoint | None = None  # [N m s/rad]
    r: PerJoint | None = None  # [-] (m/rad for prismatic joints)
    v_max: PerJoint | None = None  # [V]
    motor: str | list[str] | dict[str, str] | None = None  # a name in robots/motors/, per joint
    thermal: ThermalSection | None = None  # the windings' heating; off when left out
    saturation: SaturationSection | None = None  # the drive's limits; off when left out
    cogging: CoggingSection | None = None  # the cogging torque; off when left out
    lugre: LugreSection | None = None  # LuGre friction; off when left out

    @model_validator(mode="after")
    def _one_base(self) -> MotorTable:
        if self.file is not None and self.motor is not None:
            raise ValueError("give file (a motor table) or motor (catalogue motors), not both")
        return self


class TaskSection(Section):
    """What the controller tracks: the tool point's position (all or some of x, y, z), or its
    full pose with a fixed orientation (the initial one, or roll-pitch-yaw angles)."""

    type: Literal["position", "pose"] = "position"
    axes: str = "xyz"
    orientation_rpy_deg: Vec3 | None = None  # [deg]; default: the initial tool orientation


# --- trajectory -----------------------------------------------------------------------------


class _TrajectoryBase(Section):
    """``relative: true`` moves the path so that it starts where the tool is at t = 0 (its
    coordinates are then offsets, and the arm's absolute coordinates need not be known)."""

    relative: bool = False


class CircleSection(_TrajectoryBase):
    """``X = center + radius (cos th u + sin th w)``, ``th = phase + direction 2 pi t / period``."""

    type: Literal["circle"]
    center: Vec3  # [m]
    radius: PositiveFloat  # [m]
    period: PositiveFloat  # [s]
    plane: Literal["xy", "yz", "zx", "xz"] = "xy"
    phase_deg: float = 0.0  # [deg]
    direction: Literal[1, -1] = 1


class LineSection(_TrajectoryBase):
    """A straight move with minimum-jerk timing."""

    type: Literal["line"]
    start: Vec3  # [m]
    end: Vec3  # [m]
    duration: PositiveFloat  # [s]
    start_time: NonNegativeFloat = 0.0  # [s]


class PointToPointSection(_TrajectoryBase):
    """Straight minimum-jerk moves through points, resting ``dwell`` seconds at each."""

    type: Literal["point_to_point"]
    points: Annotated[list[Vec3], Field(min_length=2)]  # [m]
    segment_duration: PositiveFloat | list[PositiveFloat]  # [s]
    dwell: NonNegativeFloat = 0.0  # [s]
    start_time: NonNegativeFloat = 0.0  # [s]


class WaypointsSection(_TrajectoryBase):
    """A clamped cubic spline through waypoints at given times."""

    type: Literal["waypoints"]
    points: Annotated[list[Vec3], Field(min_length=2)]  # [m]
    times: list[float]  # [s]


TrajectorySection = Annotated[
    CircleSection | LineSection | PointToPointSection | WaypointsSection,
    Field(discriminator="type"),
]


# --- disturbances ---------------------------------------------------------------------------


class _DisturbanceBase(Section):
    amplitude: Scalars  # [V]
    motors: Literal["all"] | list[str] = "all"


class PulseTrainSection(_DisturbanceBase):
    """Pulses of ``amplitude`` from ``delay`` on, ``width`` (fraction) of every ``period``."""

    type: Literal["pulse_train"]
    period: PositiveFloat  # [s]
    delay: NonNegativeFloat = 0.0  # [s]
    width: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5  # [-]


class StepSection(_DisturbanceBase):
    """A step of ``amplitude`` at ``time``."""

    type: Literal["step"]
    time: NonNegativeFloat = 0.0  # [s]


class SineSection(_DisturbanceBase):
    """``amplitude sin(2 pi frequency t + phase)``."""

    type: Literal["sine"]
    frequency: PositiveFloat  # [Hz]
    phase: float = 0.0  # [rad]


class NoiseSection(_DisturbanceBase):
    """White Gaussian noise of standard deviation ``amplitude``; ``seed`` defaults to the
    experiment's seed."""

    type: Literal["noise"]
    seed: Seed | None = None


DisturbanceSection = Annotated[
    PulseTrainSection | StepSection | SineSection | NoiseSection,
    Field(discriminator="type"),
]


# --- loop and outputs -----------------------------------------------------------------------


class IntegrationSection(Section):
    """Plant integration between ticks: RK4 with ``substeps`` steps per sampling period, or a
    step length, in the plant that ``backend`` chooses.

    ``substeps: auto`` (the default) takes the fewest steps that keep every mode of the plant at
    the start (the armature circuits' ``R/L`` and the eigenvalues of the plant's Jacobian) well
    inside RK4's stability region (:mod:`voltarm.sim.step_size`). A number (or a ``step`` [s]
    that divides the sampling period) that is unstable for the motor table is refused before the
    run, with the smallest stable value.
    """

    method: Literal["rk4"] = "rk4"
    backend: Literal["auto", "compiled", "pinocchio"] = "auto"
    substeps: Annotated[int, Field(ge=1, le=1_000_000)] | Literal["auto"] = "auto"
    step: PositiveFloat | None = None  # [s]

    @model_validator(mode="after")
    def _one(self) -> IntegrationSection:
        if self.step is not None and self.substeps != "auto":
            raise ValueError("give substeps or step, not both")
        return self


class MonitorSection(Section):
    """Checks made before and during the run.

    Before the run, the desired path is followed by inverse kinematics at ``path_samples``
    instants: every point must be reachable within the joint limits, with the smallest singular
    value of the task Jacobian above ``singular_value_min``. During the run the same singular
    value is recorded at every tick, and the run stops if it falls below the threshold.

    After the run, a run that finished its horizon is ``diverged`` (not ``completed``) when its
    loop went unstable: when a motor sat at its voltage limit in more than ``saturation_max`` of
    the ticks after ``settle_time``, or when the largest task error of the second half exceeds
    ``error_max_ratio`` times the size of the desired path (the largest distance between two of
    its points), or ``error_min`` if that is larger, or (a pose task) when its orientation error
    in the second half exceeds ``orientation_error_max``.

    Before the run, ``voltarm run`` linearises the closed loop (``voltarm check``) and warns when
    it is predicted unstable; ``stability_check: strict`` refuses such a run, ``off`` skips it.

    With the motors' heating (``motors.thermal``), ``max_winding_temperature`` stops a run whose
    hottest winding passes it (``overheating: stop``, an ``OverheatingError``, status
    ``failed``) or lets it finish and says ``overheated: true`` in its summary (``flag``).
    """

    joint_limits: bool = True
    check_path: bool = True
    path_samples: Annotated[int, Field(ge=1, le=100_000)] = 200
    singular_value_min: NonNegativeFloat = 1e-3  # [m/rad]
    saturation_max: float = Field(default=0.2, ge=0.0, le=1.0)  # share of ticks
    settle_time: NonNegativeFloat = 0.1  # [s]
    error_max_ratio: PositiveFloat = 1.0  # times the path's size
    error_min: PositiveFloat = 0.01  # [m]
    orientation_error_max: PositiveFloat = 0.2  # [rad], pose tasks
    #: With ``motors.thermal``: the hottest a winding may get; ``stop`` ends the run when one
    #: passes it (status ``failed``), ``flag`` lets it run and marks it ``overheated``.
    max_winding_temperature: float | None = Field(default=None, gt=-273.15, le=1000.0)  # [°C]
    overheating: Literal["stop", "flag"] = "stop"  # past max_winding_temperature
    stability_check: Literal["warn", "strict", "off"] = "warn"


FigureFormat = Literal["png", "pdf", "svg"]


class OutputsSection(Section):
    """What a run writes. ``dir`` is relative to the config file (default: ``runs`` in the
    current directory).

    The figures are written in ``figure_format`` (one, or a list: each figure once per format;
    PDF and SVG are vector figures for a paper). ``figure_titles``: ``plain`` titles say what
    a figure shows, ``run`` adds the run's name, ``none`` leaves them out (a paper's caption
    says it). Errors are drawn in millimetres, on a linear axis unless ``error_axis: log``.
    ``voltarm figures RUN_DIR`` redraws them from a run folder, with these keys of its
    ``config.yaml`` unless its options say otherwise.
    """

    dir: ConfigPath | None = None
    figures: bool = True
    figure_format: FigureFormat | Annotated[list[FigureFormat], Field(min_length=1)] = "png"
    figure_titles: Literal["plain", "run", "none"] = "plain"
    error_axis: Literal["linear", "log"] = "linear"
    playback: bool = True
    playback_fps: PositiveFloat = 30.0  # [frames/s]
    #: Keep every this many-th tick in results.npz; ``auto``: every tick while the record stays
    #: under 128 MB, else the smallest step that keeps it there (a warning says so).
    record_every: PositiveInt | Literal["auto"] = "auto"

    @model_validator(mode="after")
    def _formats_once(self) -> OutputsSection:
        if isinstance(self.figure_format, list) and len(set(self.figure_format)) != len(
            self.figure_format
        ):
            raise ValueError(f"figure_format: a format listed twice in {self.figure_format}")
        return self

    def figure_formats(self) -> tuple[str, ...]:
        """``figure_format`` as a tuple of formats."""
        fmt = self.figure_format
        return (fmt,) if isinstance(fmt, str) else tuple(fmt)


# The ranges of the uncertainty's keys are voltarm.uncertainty's types (stated once there, where
# the functions a Python caller uses check them too).


class SensorSection(Section):
    """What the controller measures: noise, encoder quantisation, delay of whole ticks."""

    noise_q: SensorNoise = 0.0  # [rad, m]
    noise_qd: SensorNoise = 0.0  # [rad/s, m/s]
    quantization: Quantization = 0.0  # [rad, m]
    delay_ticks: DelayTicks = 0


class UncertaintySection(Section):
    """How the plant differs from the controller's nominal model."""

    payload_mass: PayloadMass = 0.0  # [kg] at the task frame
    link_mass_scale: LinkMassScale = 1.0
    motor_scale: dict[str, PositiveFloat] = {}  # parameter -> factor, e.g. {R: 1.2}
    viscous_friction: PerJoint = 0.0  # [N m s/rad, N s/m]
    coulomb_friction: PerJoint = 0.0  # [N m, N]
    sensor: SensorSection = SensorSection()


class ControllerSection(Section):
    """The controller: its registered ``type`` and that controller's parameters."""

    model_config = ConfigDict(extra="allow", frozen=True, allow_inf_nan=False)

    type: str = "fuzzy_task_space"


class ExperimentConfig(Section):
    """A whole experiment."""

    name: str | None = None
    description: str = ""
    seed: Seed = 0
    robot: RobotSection
    motors: ConfigPath | MotorTable | None = None
    task: TaskSection = TaskSection()
    controller: ControllerSection = ControllerSection()
    trajectory: TrajectorySection
    disturbance: list[DisturbanceSection] = []
    uncertainty: UncertaintySection = UncertaintySection()
    duration: PositiveFloat  # [s]
    sampling_period: PositiveFloat  # [s]
    integration: IntegrationSection = IntegrationSection()
    monitor: MonitorSection = MonitorSection()
    outputs: OutputsSection = OutputsSection()

    def controller_params(self) -> dict[str, Any]:
        """The controller section without its ``type``."""
        extra = self.controller.model_extra or {}
        return dict(extra)
