"""The electrically driven arm: rigid body (Pinocchio) plus motor bank, state ``x = [q, qd, I]``.

Eliminating the motor shaft from the paper's eqs. (1)-(5) gives (``docs/model.md``;
the paper's eq. (7) has sign and bracket typos, this is the correct form):

    (J r^-1 + r D) qdd = Km I - (B r^-1 + r C) qd - r G
    L dI/dt = v - phi - R I - Kb r^-1 qd

Dividing the first line by r: the rotor's reflected inertia ``J / r^2`` adds to the diagonal of D
(Pinocchio's ``model.armature``) and the joint sees ``Km I / r - B qd / r^2``, so one call of the
articulated-body algorithm gives ``qdd`` exactly.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin

from voltarm.actuators import MotorBank
from voltarm.errors import MotorParameterError, NonFiniteStateError, StateError
from voltarm.kernels.rigid_body import (
    FRICTION_EPS,
    Circuit,
    KinematicTree,
    Tree,
    electric_advance,
    electric_derivative,
    electric_rk4,
)
from voltarm.robot import Robot

FloatArray = np.ndarray


class ElectricArm:
    """A rigid arm whose every active joint is driven by a geared PMDC motor.

    Args:
        robot: The rigid-body model.
        motors: One motor per active joint of ``robot``.
        backend: ``"compiled"`` (default): the derivative and the RK4 steps run in the numba
            kernels of :mod:`voltarm.kernels.rigid_body` (the same algorithm as Pinocchio's
            ``aba``, without Python in the loop); ``"pinocchio"``: one ``pinocchio.aba`` call
            per derivative from Python. Both give the same result to rounding.
        rigid_body: The plant's own rigid-body model (default ``robot.model``); a perturbed copy
            (payload, mass errors) makes the plant differ from the controller's model.
        viscous: Viscous joint friction [N m s/rad or N s/m], scalar or per joint.
        coulomb: Coulomb joint friction [N m or N], scalar or per joint, smoothed as
            ``F_c tanh(qd / 1e-3)``.

    Attributes:
        backend: The backend in use: ``"pinocchio"`` when asked for, or when the model has a
            joint the compiled kernels do not cover (a ``RuntimeWarning`` says which).
        backend_reason: Why the backend is Pinocchio's ("" with the compiled one).
        kernel_model: The plant's model for the compiled kernels and the compiled loop
            (:class:`~voltarm.kernels.rigid_body.Tree`, :class:`~voltarm.kernels.rigid_body.
            Circuit`), or None with the Pinocchio backend.

    Raises:
        MotorParameterError: If the motor count does not match the active joints.
        UnsupportedJointError: If an active joint moves only massless links
            (:meth:`Robot.check_inertia`).
    """

    def __init__(
        self,
        robot: Robot,
        motors: MotorBank,
        backend: str = "compiled",
        rigid_body: pin.Model | None = None,
        viscous: float | FloatArray = 0.0,
        coulomb: float | FloatArray = 0.0,
    ) -> None:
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
        model = pin.Model(robot.model if rigid_body is None else rigid_body)
        model.armature = np.array(motors.reflected_inertia)
        self._model = model
        self._data = model.createData()
        # Coefficients of the hot path, precomputed once.
        self._km_r = np.array(motors.Km / motors.r)
        self._b_r2 = np.array(motors.B / motors.r**2)
        self._kb_r = np.array(motors.Kb / motors.r)
        self._R = np.array(motors.R)
        self._inv_L = np.array(1.0 / motors.L)
        self.viscous = np.broadcast_to(np.asarray(viscous, dtype=float), (self.n,)).copy()
        self.coulomb = np.broadcast_to(np.asarray(coulomb, dtype=float), (self.n,)).copy()
        self._v_max = np.array(motors.v_max)
        self._lower = np.array(robot.lower_limits)
        self._upper = np.array(robot.upper_limits)
        self._no_lower = np.full(self.n, -np.inf)
        self._no_upper = np.full(self.n, np.inf)
        if backend not in ("compiled", "pinocchio"):
            raise ValueError(f"backend must be 'compiled' or 'pinocchio', got {backend!r}")
        self.backend = backend
        self.backend_reason = "" if backend == "compiled" else "Pinocchio backend requested"
        self.kernel_model: tuple[Tree, Circuit] | None = None
        if backend == "compiled":
            try:
                tree = KinematicTree.from_pinocchio(model).kernel()
            except ValueError as exc:  # a joint the kernels do not know: stay with Pinocchio
                self.backend = "pinocchio"
                self.backend_reason = f"Pinocchio backend instead of the compiled one: {exc}"
                warnings.warn(self.backend_reason, RuntimeWarning, stacklevel=2)
            else:
                circuit = Circuit(
                    self._km_r,
                    self._b_r2,
                    self._kb_r,
                    self._R,
                    self._inv_L,
                    self.viscous,
                    self.coulomb,
                )
                self.kernel_model = (tree, circuit)
                self._kernel_tuples = (tuple(tree), tuple(circuit))

    # --- state --------------------------------------------------------------------------------

    @property
    def state_size(self) -> int:
        """Length of x: ``3 n``."""
        return 3 * self.n

    def initial_state(
        self,
        q: FloatArray,
        qd: FloatArray | None = None,
        current: FloatArray | None = None,
    ) -> FloatArray:
        """Stack ``[q, qd, I]`` (zeros where not given) and check it.

        Raises:
            StateError: On a wrong shape or a non-finite value.
        """
        n = self.n
        x = np.concatenate(
            [
                np.asarray(q, dtype=float).reshape(-1),
                np.zeros(n) if qd is None else np.asarray(qd, dtype=float).reshape(-1),
                np.zeros(n) if current is None else np.asarray(current, dtype=float).reshape(-1),
            ]
        )
        return self.check_state(x)

    def check_state(self, x: FloatArray) -> FloatArray:
        """Return x as a float array after checking its shape and finiteness.

        Raises:
            StateError: On a wrong shape or a non-finite value (names the entries).
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.state_size,):
            raise StateError(
                f"state must have shape ({self.state_size},) = [q, qd, I] for {self.n} joints, "
                f"got {x.shape}"
            )
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise StateError(f"state has non-finite entries at {self._describe(bad)}")
        return x

    def _describe(self, idx: FloatArray) -> str:
        names = self.robot.joint_names
        parts = []
        for i in idx[:6]:
            block, j = divmod(int(i), self.n)
            parts.append(f"{('q', 'qd', 'I')[block]}[{names[j]}]")
        return ", ".join(parts)

    def split(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Views ``(q, qd, I)`` of a state."""
        n = self.n
        return x[:n], x[n : 2 * n], x[2 * n :]

    # --- dynamics -----------------------------------------------------------------------------

    def derivative(self, x: FloatArray, v: FloatArray, phi: FloatArray) -> FloatArray:
        """State derivative ``xdot = [qd, qdd, dI/dt]`` (docs/model.md; paper eq. 6, corrected).

        Args:
            x: State ``[q, qd, I]`` (rad or m, rad/s or m/s, A). Not checked: hot path.
            v: Voltage at the motor terminals [V] (already through the amplifier).
            phi: Disturbance voltage in the armature circuit [V] (eq. 8).

        Returns:
            The derivative, length ``3 n``.
        """
        if self.kernel_model is not None:
            return electric_derivative(
                np.asarray(x, dtype=float), np.asarray(v - phi, dtype=float), *self._kernel_tuples
            )
        return self._derivative(x, v - phi)

    def _derivative(self, x: FloatArray, u: FloatArray) -> FloatArray:
        n = self.n
        qd = x[n : 2 * n]
        current = x[2 * n :]
        tau = self._km_r * current - self._b_r2 * qd - self.friction(qd)
        qdd = pin.aba(self._model, self._data, x[:n], qd, tau)
        didt = (u - self._R * current - self._kb_r * qd) * self._inv_L
        return np.concatenate((qd, qdd, didt))

    def friction(self, qd: FloatArray) -> FloatArray:
        """Joint friction torque ``viscous qd + coulomb tanh(qd / eps)`` [N m or N]."""
        return self.viscous * qd + self.coulomb * np.tanh(qd / FRICTION_EPS)

    def step(
        self,
        x: FloatArray,
        v: FloatArray,
        phi: FloatArray,
        dt: float,
        substeps: int = 4,
    ) -> FloatArray:
        """Advance the state by ``dt`` with fixed-step RK4, ``v`` and ``phi`` held constant.

        The commanded voltage goes through the amplifier (:meth:`MotorBank.saturate`) once.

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
        u = self.motors.saturate(v) - phi
        h = dt / substeps
        if self.kernel_model is not None:
            x = electric_rk4(np.asarray(x, dtype=float), u, h, substeps, *self._kernel_tuples)
        else:
            half = 0.5 * h
            sixth = h / 6.0
            f = self._derivative
            for _ in range(substeps):
                k1 = f(x, u)
                k2 = f(x + half * k1, u)
                k3 = f(x + half * k2, u)
                k4 = f(x + h * k3, u)
                x = x + sixth * (k1 + 2.0 * (k2 + k3) + k4)
        if not np.isfinite(x).all():
            where = self._describe(np.flatnonzero(~np.isfinite(x)))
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
        """:meth:`step` for the simulation loop, in one compiled call (compiled backend): the
        state after ``dt`` and a status, 0 fine, 1 non-finite, 2 a joint outside its limits.
        It raises nothing; the loop turns the status into an error with its context."""
        lo = self._lower if check_limits else self._no_lower
        hi = self._upper if check_limits else self._no_upper
        if self.kernel_model is not None:
            x_new, status = electric_advance(
                x, v, phi, self._v_max, lo, hi, dt / substeps, substeps, *self._kernel_tuples
            )
            return x_new, int(status)
        try:
            x_new = self.step(x, v, phi, dt, substeps)
        except NonFiniteStateError:
            return x, 1
        q = x_new[: self.n]
        if np.any(q < lo - 1e-9) or np.any(q > hi + 1e-9):
            return x_new, 2
        return x_new, 0

    # --- energy (for the power balance of docs/model.md) ----------------------------------------

    def stored_energy(self, x: FloatArray) -> float:
        """Kinetic (links and rotors) + potential + magnetic energy [J] of the plant's bodies."""
        q, qd, current = self.split(np.asarray(x, dtype=float))
        model, data = self._model, self._data
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T - np.diag(model.armature)
        kinetic = 0.5 * float(qd @ M @ qd)
        potential = float(pin.computePotentialEnergy(model, data, q))
        rotor = 0.5 * float(np.sum(self.motors.reflected_inertia * qd**2))
        magnetic = 0.5 * float(np.sum(self.motors.L * current**2))
        return kinetic + rotor + potential + magnetic

    def power(self, x: FloatArray, v: FloatArray, phi: FloatArray) -> dict[str, float]:
        """Power flows [W], summed over the motors: supplied ``v I``, resistive ``R I^2``,
        damping ``B qd^2 / r^2``, and absorbed by the disturbance ``phi I``."""
        _, qd, current = self.split(np.asarray(x, dtype=float))
        m = self.motors
        return {
            "input": float(np.sum(v * current)),
            "resistive": float(np.sum(m.R * current**2)),
            "damping": float(np.sum(m.B * qd**2 / m.r**2) + np.sum(self.friction(qd) * qd)),
            "disturbance": float(np.sum(phi * current)),
        }
