"""The electrically driven arm: what its two backends share, and the factory that picks one.

:class:`ElectricArm` is the electrically driven arm of ``docs/model.md`` (a Pinocchio rigid body
plus an :class:`~voltarm.plants.electric.ElectricModel`): construction, state layout, checks,
energy. :class:`~voltarm.plants.PinocchioArm` and :class:`~voltarm.plants.CompiledArm` implement
its derivative and its sampling period, the first with ``pinocchio.aba`` from Python, the second
in the numba kernels; each names its backend where it is defined (``class CompiledArm(
ElectricArm, backend="compiled")``), which enters it in :data:`ARM_CLASSES`.

:func:`electric_arm` is the factory: it takes the backend :func:`~voltarm.plants.backend.
choose_backend` names and builds that class. ``ElectricArm(robot, motors, ...)`` is the same
call (the base class, called, calls the factory), so this module imports neither backend.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from voltarm.actuators import MotorBank
from voltarm.errors import (
    BackendError,
    BackendFallbackWarning,
    MotorParameterError,
    NonFiniteStateError,
    StateError,
)
from voltarm.plants.backend import choose_backend
from voltarm.plants.electric import ElectricModel
from voltarm.plants.protocol import PlantDescription
from voltarm.robot import Robot

FloatArray = np.ndarray


class _BuiltByTheFactory(type):
    """The metaclass of :class:`ElectricArm`: calling the base class itself calls
    :func:`electric_arm`; calling a backend's class builds that class."""

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        if cls is ElectricArm:
            return _build(3, *args, **kwargs)
        return super().__call__(*args, **kwargs)


class ElectricArm(metaclass=_BuiltByTheFactory):
    """A rigid arm whose every active joint is driven by a geared PMDC motor (a :class:`Plant`).

    ``ElectricArm(robot, motors, backend=...)`` is :func:`electric_arm`: it returns a
    :class:`~voltarm.plants.CompiledArm` or a :class:`~voltarm.plants.PinocchioArm` (both give
    the same result to rounding); with ``backend="auto"`` (the default) and a joint the compiled
    kernels do not cover, it says so in one line (a :class:`~voltarm.errors.BackendFallbackWarning`,
    a ``RuntimeWarning``) and takes Pinocchio's. A backend's class may be built directly too
    (``CompiledArm(robot, motors)``), without the choice.

    Args:
        robot: The rigid-body model.
        motors: One motor per active joint of ``robot``.
        backend: ``"auto"``, ``"compiled"`` or ``"pinocchio"`` (:func:`choose_backend`); a
            backend's class accepts only its own name (or None, ``"auto"``).
        rigid_body: The plant's own rigid-body model (default ``robot.model``); a perturbed copy
            (payload, mass errors) makes the plant differ from the controller's model.
        viscous: Viscous joint friction [N m s/rad or N s/m], scalar or per joint.
        coulomb: Coulomb joint friction [N m or N], scalar or per joint, smoothed as
            ``F_c tanh(qd / 1e-3)``.

    Attributes:
        backend: ``"compiled"`` or ``"pinocchio"``.
        backend_reason: Why Pinocchio's when ``auto`` fell back to it ("" otherwise).
        electric: The :class:`~voltarm.plants.electric.ElectricModel` both backends evaluate.

    Raises:
        BackendError: On an unknown backend, or ``"compiled"`` with a joint the kernels do not
            cover.
        MotorParameterError: If the motor count does not match the active joints.
        UnsupportedJointError: If an active joint moves only massless links
            (:meth:`Robot.check_inertia`).
    """

    backend: str = ""
    backend_reason: str = ""

    #: The class of each backend, entered by its definition (:meth:`__init_subclass__`).
    ARM_CLASSES: ClassVar[dict[str, type[ElectricArm]]] = {}

    def __init_subclass__(cls, backend: str = "", **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if backend:
            if backend in ElectricArm.ARM_CLASSES:
                raise ValueError(f"the plant backend {backend!r} is defined twice")
            cls.backend = backend
            ElectricArm.ARM_CLASSES[backend] = cls

    def __init__(
        self,
        robot: Robot,
        motors: MotorBank,
        backend: str | None = None,
        rigid_body: pin.Model | None = None,
        viscous: float | FloatArray = 0.0,
        coulomb: float | FloatArray = 0.0,
    ) -> None:
        if backend not in (None, "auto", self.backend):
            raise BackendError(f"{type(self).__name__} is the {self.backend!r} backend, "
                               f"not {backend!r}")  # fmt: skip
        if motors.n != robot.nv:
            raise MotorParameterError(
                "motors",
                f"the table has {motors.n} motors but the robot has {robot.nv} active joints",
                f"give one motor per joint: {', '.join(robot.joint_names)}",
            )
        robot.check_inertia()
        self.robot = robot
        self.motors = motors
        self.n = robot.nv
        self.electric = ElectricModel.from_motors(robot, motors, viscous, coulomb)
        model = pin.Model(robot.model if rigid_body is None else rigid_body)
        model.armature = np.array(self.electric.armature)
        self._model = model
        self._data = model.createData()

    # --- state layout and checks ----------------------------------------------------------

    @property
    def state_size(self) -> int:
        """Length of x: ``3 n``, plus n with the winding temperatures (``motors.thermal``), n
        with the housings' (two thermal nodes) and n with the bristle deflections
        (``motors.lugre``)."""
        return self.electric.blocks * self.n

    @property
    def state_blocks(self) -> tuple[str, ...]:
        """The state's blocks of n (:attr:`ElectricModel.state_blocks`)."""
        return self.electric.state_blocks

    @property
    def description(self) -> PlantDescription:
        """The frozen description for the record."""
        return PlantDescription(
            robot=self.robot.name,
            end_effector=self.robot.end_effector,
            joint_names=self.electric.joint_names,
            backend=self.backend,
            backend_reason=self.backend_reason,
            v_max=tuple(float(v) for v in self.electric.v_max),
            drive=self._drive_meta(),
        )

    def _drive_meta(self) -> dict[str, Any] | None:
        """What the summary needs of the drive's limits and the heating (None without them)."""
        e = self.electric
        if e.thermal is None and e.limits is None:
            return None
        out: dict[str, Any] = {"Km": (e.km_r * np.asarray(e.gear)).tolist()}
        if e.limits is not None:
            for key, on in e.limits.limited().items():
                if on:
                    out[key] = [float(v) for v in getattr(e.limits, key)]
        if e.thermal is not None:
            out["ambient"] = e.thermal.ambient.tolist()
            out["tempcoef"] = np.asarray(e.thermal.tempcoef).tolist()
            out["reftemp"] = np.asarray(e.thermal.reftemp).tolist()
        return out

    def initial_state(
        self,
        q: Sequence[float] | FloatArray,
        qd: Sequence[float] | FloatArray | None = None,
        current: Sequence[float] | FloatArray | None = None,
    ) -> FloatArray:
        """Stack ``[q, qd, I]`` (zeros where not given), the windings at ambient with the
        thermal model and the bristles relaxed with LuGre friction, and check it.

        Raises:
            StateError: On a wrong shape or a non-finite value.
        """
        n = self.n
        blocks = [
            np.asarray(q, dtype=float).reshape(-1),
            np.zeros(n) if qd is None else np.asarray(qd, dtype=float).reshape(-1),
            np.zeros(n) if current is None else np.asarray(current, dtype=float).reshape(-1),
        ]
        th = self.electric.thermal
        if th is not None:  # the winding, and the housing with two nodes, at ambient
            blocks.extend([np.array(th.ambient)] * (2 if th.two_node else 1))
        if self.electric.lugre is not None:
            blocks.append(np.zeros(n))  # the bristles relaxed
        return self.check_state(np.concatenate(blocks))

    def check_state(self, x: FloatArray) -> FloatArray:
        """Return x as a float array after checking its shape and finiteness.

        Raises:
            StateError: On a wrong shape or a non-finite value (names the entries).
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.state_size,):
            raise StateError(
                f"state must have shape ({self.state_size},) = "
                f"[{', '.join(self.electric.state_blocks)}] for {self.n} joints, "
                f"got {x.shape}"
            )
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise StateError(f"state has non-finite entries at {self.describe_state(bad)}")
        return x

    def describe_state(self, idx: Any) -> str:
        """Name state entries for messages: ``"q[joint1], I[joint3]"``."""
        return self.electric.describe_state(idx)

    def split(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Views ``(q, qd, I)`` of a state."""
        n = self.n
        return x[:n], x[n : 2 * n], x[2 * n : 3 * n]

    def temperature(self, x: FloatArray) -> FloatArray | None:
        """The winding temperatures [°C] of a state, or None without the thermal model."""
        return self.electric.block(x, "T")

    def bristle(self, x: FloatArray) -> FloatArray | None:
        """The LuGre bristle deflections [rad, at the motor shafts] of a state, or None without
        LuGre friction."""
        return self.electric.block(x, "z")

    def overheated(self, x: FloatArray) -> int | None:
        """The first motor whose winding is above the temperature that stops the run
        (``monitor.max_winding_temperature``), or None."""
        th, temp = self.electric.thermal, self.temperature(x)
        if th is None or th.stop_above is None or temp is None:
            return None
        hot = np.flatnonzero(temp > th.stop_above)
        return int(hot[0]) if hot.size else None

    def lugre_stage_rates(self, x: FloatArray, h: float) -> FloatArray | None:
        """The rates [1/s] at which the stages of an RK4 step of h damp the sticking shafts:
        the eigenvalues of ``D(q)^-1 diag(c / r^2)``, ``c`` the damping the stages see
        (:meth:`~voltarm.actuators.lugre.LuGre.stage_damping`) and D the joint inertia with the
        rotors at x's ``q`` (the joints coupled, as they stick together); None without LuGre
        friction."""
        e = self.electric
        if e.lugre is None:
            return None
        assert e.gear is not None
        D = self._inertia(np.asarray(x[: self.n], dtype=float))
        damping = np.asarray(e.lugre.stage_damping(h) / e.gear**2, dtype=float)
        root = np.sqrt(damping)  # D^-1 C is similar to the symmetric C^1/2 D^-1 C^1/2
        sym = root[:, None] * np.linalg.inv(D) * root[None, :]
        return np.asarray(np.linalg.eigvalsh(sym), dtype=float)

    def _inertia(self, q: FloatArray) -> FloatArray:
        """The joint inertia D(q) with the rotors as armature (Pinocchio's ``crba``, which
        fills the upper triangle, made symmetric)."""
        D = pin.crba(self._model, self._data, q)
        return np.asarray(np.triu(D) + np.triu(D, 1).T)

    def limit_violation(self, q: FloatArray, check_limits: bool = True) -> int | None:
        """The first joint outside its limits (:meth:`ElectricModel.limit_violation`)."""
        return self.electric.limit_violation(q, check_limits)

    def joint_limits(self, j: int) -> tuple[float, float]:
        """Position limits of joint j [rad or m]."""
        return float(self.electric.lower[j]), float(self.electric.upper[j])

    def reference(self) -> ElectricArm:
        """The same arm on Pinocchio's backend (the reference every backend is checked
        against; the arm itself when it is that backend, or when its class has a derivative of
        its own): for the analyses that evaluate the derivative from Python a few times,
        without a compiled kernel's first compilation. Built from the arm's own rigid body
        (payload and armature included) and motors."""
        twin = ElectricArm.ARM_CLASSES["pinocchio"]
        own = ElectricArm.ARM_CLASSES.get(self.backend)
        if isinstance(self, twin) or type(self).derivative is not getattr(own, "derivative", None):
            return self  # Pinocchio's already, or a derivative of its own (a subclass's)
        e = self.electric
        return twin(self.robot, self.motors, None, self._model, e.viscous, e.coulomb)

    def amplifier(self, v: FloatArray) -> FloatArray:
        """Commanded voltage -> applied voltage, clipped to ``±v_max`` [V]."""
        return self.electric.amplifier(v)

    def friction(self, qd: FloatArray) -> FloatArray:
        """Joint friction torque ``viscous qd + coulomb tanh(qd / eps)`` [N m or N]."""
        return self.electric.friction(qd)

    # --- dynamics (each backend) ------------------------------------------------------------

    def derivative(self, x: FloatArray, v: FloatArray, phi: FloatArray) -> FloatArray:
        """State derivative ``xdot = [qd, qdd, dI/dt, ...]``, the rates of every block of x
        (docs/model.md; paper eq. 6, corrected).

        Args:
            x: State ``[q, qd, I]`` (rad or m, rad/s or m/s, A). Not checked: hot path.
            v: Voltage at the motor terminals [V] (already through the amplifier).
            phi: Disturbance voltage in the armature circuit [V] (eq. 8).
        """
        raise NotImplementedError

    def _rk4(self, x: FloatArray, u: FloatArray, h: float, substeps: int) -> FloatArray:
        raise NotImplementedError

    def integrate(
        self,
        x: FloatArray,
        v: FloatArray,
        phi: FloatArray,
        dt: float,
        substeps: int = 4,
    ) -> FloatArray:
        """Advance the state by ``dt`` with fixed-step RK4, ``v`` and ``phi`` held constant.

        The commanded voltage goes through the amplifier once. Unlike :meth:`advance` it checks
        no limits and raises on a non-finite state.

        Args:
            x: State at the start of the interval.
            v: Commanded voltage [V], held over the interval (zero-order hold).
            phi: Disturbance voltage [V], held over the interval.
            dt: Interval length [s].
            substeps: Number of RK4 steps of length ``dt / substeps``.

        Returns:
            The state at the end of the interval (a new array).

        Raises:
            NonFiniteStateError: If the state becomes NaN or infinite.
        """
        x = self._rk4(np.asarray(x, dtype=float), self.amplifier(v) - phi, dt / substeps,
                      substeps)  # fmt: skip
        if not np.isfinite(x).all():
            where = self.describe_state(np.flatnonzero(~np.isfinite(x)))
            raise NonFiniteStateError(f"the plant state became non-finite at {where}")
        return x

    def advance(
        self,
        x: FloatArray,
        v: FloatArray,
        phi: FloatArray,
        dt: float,
        substeps: int,
        check_limits: bool = True,
    ) -> tuple[FloatArray, int]:
        """One sampling period (:meth:`voltarm.plants.Plant.advance`)."""
        raise NotImplementedError

    # --- energy (for the power balance of docs/model.md) ----------------------------------------

    def stored_energy(self, x: FloatArray) -> float:
        """Kinetic (links and rotors) + potential (gravity, cogging) + magnetic energy [J] of the
        plant's bodies."""
        q, qd, current = self.split(np.asarray(x, dtype=float))
        model, data = self._model, self._data
        M = self._inertia(q) - np.diag(model.armature)  # the links' alone
        kinetic = 0.5 * float(qd @ M @ qd)
        potential = float(pin.computePotentialEnergy(model, data, q))
        rotor = 0.5 * float(np.sum(self.electric.armature * qd**2))
        magnetic = 0.5 * float(np.sum(self.electric.inductance * current**2))
        cog = self.electric.cogging
        if cog is not None:  # the cogging torque's potential, at the motor angles q / r
            potential += cog.energy(q / np.asarray(self.electric.gear))
        z = self.bristle(np.asarray(x, dtype=float))
        if self.electric.lugre is not None and z is not None:  # the bristles' spring
            potential += self.electric.lugre.energy(z)
        return kinetic + rotor + potential + magnetic

    def power(self, x: FloatArray, v: FloatArray, phi: FloatArray) -> dict[str, float]:
        """Power flows [W], summed over the motors: supplied ``v I``, resistive ``R(T) I^2``,
        damping ``B qd^2 / r^2`` plus friction (LuGre's: its torque's work less what its
        bristles store), and absorbed by the disturbance ``phi I``."""
        x = np.asarray(x, dtype=float)
        _, qd, current = self.split(x)
        e = self.electric
        damping = float(np.sum(e.b_r2 * qd**2) + np.sum(self.friction(qd) * qd))
        z = self.bristle(x)
        if e.lugre is not None and z is not None:  # its work F w less the bristles' spring's
            assert e.gear is not None
            w = qd / e.gear
            damping += float(np.sum(e.lugre.mean_torque(z, w, 0.0) * w
                                    - e.lugre.stiffness * z * e.lugre.rate(z, w)))  # fmt: skip
        return {
            "input": float(np.sum(v * current)),
            "resistive": float(np.sum(e.winding_resistance(self.temperature(x)) * current**2)),
            "damping": damping,
            "disturbance": float(np.sum(phi * current)),
        }


def _build(
    stacklevel: int,
    robot: Robot,
    motors: MotorBank,
    backend: str = "auto",
    rigid_body: pin.Model | None = None,
    viscous: float | FloatArray = 0.0,
    coulomb: float | FloatArray = 0.0,
) -> ElectricArm:
    chosen, reason = choose_backend(robot.model if rigid_body is None else rigid_body, backend)
    if chosen not in ElectricArm.ARM_CLASSES:  # pragma: no cover - voltarm.plants defines both
        raise BackendError(f"no plant class for the {chosen!r} backend is defined")
    arm = ElectricArm.ARM_CLASSES[chosen](robot, motors, None, rigid_body, viscous, coulomb)
    if reason:
        arm.backend_reason = reason
        warnings.warn(reason, BackendFallbackWarning, stacklevel=stacklevel)
    return arm


def electric_arm(
    robot: Robot,
    motors: MotorBank,
    backend: str = "auto",
    rigid_body: pin.Model | None = None,
    viscous: float | FloatArray = 0.0,
    coulomb: float | FloatArray = 0.0,
) -> ElectricArm:
    """The electric arm of ``robot`` driven by ``motors``, on the backend that
    :func:`~voltarm.plants.backend.choose_backend` names for it (the arguments are
    :class:`ElectricArm`'s).

    Raises:
        BackendError: On an unknown backend, or ``"compiled"`` with a joint the kernels do not
            cover (``.joint`` names it).
        MotorParameterError: If the motor count does not match the active joints.
        UnsupportedJointError: If an active joint moves only massless links.
    """
    return _build(3, robot, motors, backend, rigid_body, viscous, coulomb)
