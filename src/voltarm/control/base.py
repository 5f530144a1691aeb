"""The small interface every voltage controller shares, and the registry that names them.

A controller runs at the ticks ``t = k T`` (the loop owns time and calls :meth:`Controller.step`
once per tick, starting at ``t = 0``). It returns the commanded motor voltages; the amplifier of
the plant saturates them at ``±v_max`` (the ``sat`` of eq. 16). What a controller wants to
have recorded it publishes in :attr:`Controller.telemetry`, arrays it overwrites at every tick.

A new controller is one new file in ``voltarm.control`` whose class is decorated with
:func:`register`, together with a pydantic model of its parameters, and its import in
``voltarm/control/__init__.py`` (``docs/controller.md`` shows one written out). A parameter model
resolves what it leaves to the run (``auto`` values, gains from the model) once, in
:meth:`ControllerParams.resolve`, for the run's :class:`ControllerSetting`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.errors import ConfigError
from voltarm.robot import Robot, Task

if TYPE_CHECKING:  # the abstract interface does not depend on the compiled loop
    from voltarm.kernels.loop import ControllerKernel
from voltarm.validation import StrictModel

FloatArray = np.ndarray


@dataclass(frozen=True)
class ControllerSetting:
    """What a controller's parameters are resolved against (:meth:`ControllerParams.resolve`).

    Attributes:
        robot, motors: The controller's nominal model.
        task: The tracked task coordinates.
        sampling_period: T [s].
        q0: The initial configuration.
        configurations: Configurations along the path (the path check's).
        path_scale: The desired path's bounding-box diagonal [m], largest speed [m/s] and
            largest acceleration [m/s^2] over the run.
        delay: The sensor's delay [ticks].
        trajectory: The desired path. duration: The run's length [s].
    """

    robot: Robot
    motors: MotorBank
    task: Task
    sampling_period: float
    q0: FloatArray
    configurations: Sequence[FloatArray] = ()
    path_scale: tuple[float, float, float] | None = None
    delay: int = 0
    trajectory: Any = None
    duration: float = 0.0


@dataclass(frozen=True)
class Resolved:
    """Parameters with nothing left to the run, and what the resolution chose.

    Attributes:
        params: The resolved parameters (the controller and everything after read these).
        auto: With ``gains: auto``, the gains chosen and why
            (:class:`voltarm.control.design.AutoGains` for the paper's controller,
            :class:`voltarm.control.design.baseline.BaselineGains` for a baseline), else None.
        null_space_motion: For a redundant arm under ``gains: auto``, the (law's) ideal closed
            loop's joint motion with the chosen posture
            (:class:`voltarm.analysis.posture.PostureCheck`).
    """

    params: ControllerParams
    auto: Any = None
    null_space_motion: Any = None


class ControllerParams(StrictModel):
    """Base of every controller's parameter model: frozen, unknown keys refused, numbers
    finite and never booleans."""

    def resolve(self, setting: ControllerSetting) -> Resolved:
        """The parameters for the run in ``setting``, every ``auto`` resolved (once: the
        experiment calls this before it builds the controller). The default: as given."""
        return Resolved(self)


class Controller(ABC):
    """A discrete-time voltage controller.

    Args:
        robot: The controller's model of the arm (kinematics it may use).
        motors: The controller's nominal motor table.
        sampling_period: T [s].
    """

    #: Registry name, set by :func:`register`.
    name: str = ""

    def __init__(self, robot: Robot, motors: MotorBank, sampling_period: float) -> None:
        self.robot = robot
        self.motors = motors
        self.T = float(sampling_period)
        self.telemetry: dict[str, FloatArray] = {}

    @abstractmethod
    def reset(self) -> None:
        """Forget all internal state (estimates, previous measurements) before a run."""

    @abstractmethod
    def step(
        self,
        t: float,
        q: FloatArray,
        qd: FloatArray,
        x_d: FloatArray,
        v_d: FloatArray,
        a_d: FloatArray,
    ) -> FloatArray:
        """One controller update at tick time ``t``.

        Args:
            t: Tick time ``k T`` [s].
            q: Measured joint positions [rad or m].
            qd: Measured joint velocities [rad/s or m/s].
            x_d: Desired task position at ``t`` [m].
            v_d: Desired task velocity [m/s].
            a_d: Desired task acceleration [m/s^2].

        Returns:
            Commanded motor voltages [V], before the amplifier's saturation.
        """

    def compiled_tick(self, record: dict[str, FloatArray]) -> ControllerKernel | None:
        """The controller's tick as a compiled kernel for :mod:`voltarm.kernels.loop`, bound
        to the run's ``record`` (``v_cmd`` and the telemetry, one row per tick), or None: the
        default, which runs the Python loop. Called after :meth:`reset`."""
        return None


P = TypeVar("P", bound=ControllerParams)
C = TypeVar("C", bound=type[Controller])


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller: its class and its parameter model."""

    name: str
    cls: type[Controller]
    params: type[ControllerParams]
    summary: str


CONTROLLERS: dict[str, ControllerSpec] = {}


def register(name: str, params: type[ControllerParams]) -> Callable[[C], C]:
    """Class decorator that adds a controller to :data:`CONTROLLERS` under ``name``."""

    def deco(cls: C) -> C:
        if name in CONTROLLERS:
            raise ValueError(f"controller {name!r} is registered twice")
        cls.name = name
        doc = (cls.__doc__ or "").strip().splitlines()
        CONTROLLERS[name] = ControllerSpec(name, cls, params, doc[0] if doc else "")
        return cls

    return deco


def controller_spec(name: str) -> ControllerSpec:
    """The registered controller called ``name``.

    Raises:
        ConfigError: If no controller has that name (lists the registered ones).
    """
    if name not in CONTROLLERS:
        valid = ", ".join(sorted(CONTROLLERS))
        raise ConfigError(f"controller.type: unknown controller {name!r}; valid types: {valid}")
    return CONTROLLERS[name]


def make_controller(
    name: str,
    robot: Robot,
    motors: MotorBank,
    sampling_period: float,
    params: ControllerParams | dict[str, Any],
    task: Task | None = None,
) -> Controller:
    """Build a registered controller from validated (or raw) parameters.

    Args:
        task: The tracked task coordinates (default: the tool point's position).
    """
    spec = controller_spec(name)
    if not isinstance(params, spec.params):
        params = spec.params.model_validate(params)
    return spec.cls(robot, motors, sampling_period, params, task)  # type: ignore[call-arg]
