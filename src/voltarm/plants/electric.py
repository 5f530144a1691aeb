"""The electric model of an arm, once: the frozen description that every plant consumes.

Eliminating the motor shaft from the paper's eqs. (1)-(5) gives (``docs/model.md``; the paper's
eq. (7) has sign and bracket typos, this is the correct form):

    (J r^-1 + r D) qdd = Km I - (B r^-1 + r C) qd - r G
    L dI/dt = v - phi - R I - Kb r^-1 qd

Dividing the first line by r: the rotor's reflected inertia ``J / r^2`` adds to the diagonal of D
(Pinocchio's ``model.armature``) and the joint sees ``Km I / r - B qd / r^2`` minus the joint
friction, so one call of the articulated-body algorithm gives ``qdd`` exactly.

:class:`ElectricModel` holds everything of that model that is not the rigid body: the circuit
coefficients, the rotor damping, the friction and its smoothing, the rotor armature, the amplifier
limits, the joint limits and their tolerance. The Pinocchio plant evaluates it with numpy, the
compiled plant hands :meth:`ElectricModel.drive` to the kernels; neither has its own copy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.actuators.cogging import Cogging
from voltarm.actuators.limits import DriveLimits
from voltarm.actuators.lugre import LuGre
from voltarm.actuators.thermal import Thermal
from voltarm.kernels.amplifier import amplify
from voltarm.kernels.plant import FRICTION_EPS, LIMIT_TOLERANCE, Drive
from voltarm.robot import Robot

FloatArray = np.ndarray

__all__ = ["FRICTION_EPS", "LIMIT_TOLERANCE", "ElectricModel"]


def _frozen(values: float | FloatArray, n: int) -> FloatArray:
    arr = np.broadcast_to(np.asarray(values, dtype=float), (n,)).copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class ElectricModel:
    """The drive and limits of an electrically driven arm, per joint, read-only arrays of n.

    Attributes:
        joint_names: The driven joints, in state order.
        km_r: ``Km / r`` [N m/A or N/A]: joint torque per ampere.
        b_r2: ``B / r^2`` [N m s/rad]: rotor damping seen at the joint.
        kb_r: ``Kb / r`` [V s/rad]: back-EMF per joint velocity.
        resistance: ``R`` [ohm]. inv_inductance: ``1 / L`` [1/H]. inductance: ``L`` [H].
        viscous: Viscous joint friction [N m s/rad or N s/m].
        coulomb: Coulomb joint friction [N m or N], smoothed as ``tanh(qd / FRICTION_EPS)``.
        armature: The rotors' reflected inertia ``J / r^2`` [kg m^2 or kg], added to D.
        v_max: Amplifier limits [V]: the applied voltage is ``clip(v_cmd, -v_max, v_max)``.
        lower, upper: Joint position limits [rad or m] (``∓inf`` for a continuous joint).
        friction_eps: :data:`FRICTION_EPS`. limit_tolerance: :data:`LIMIT_TOLERANCE`.
        gear: The gear ratios ``r`` (the torque limit is the motor's, ``Km I``).
        thermal: The windings' heating, or None (the resistance stays ``R``; state ``3 n``).
        limits: The drive's torque, current and current-rate limits, or None.
        cogging: The motors' cogging torque, or None.
        lugre: LuGre friction at the motor shafts, or None.
    """

    joint_names: tuple[str, ...]
    km_r: FloatArray
    b_r2: FloatArray
    kb_r: FloatArray
    resistance: FloatArray
    inv_inductance: FloatArray
    inductance: FloatArray
    viscous: FloatArray
    coulomb: FloatArray
    armature: FloatArray
    v_max: FloatArray
    lower: FloatArray
    upper: FloatArray
    friction_eps: float = FRICTION_EPS
    limit_tolerance: float = LIMIT_TOLERANCE
    gear: FloatArray | None = None
    thermal: Thermal | None = None
    limits: DriveLimits | None = None
    cogging: Cogging | None = None
    lugre: LuGre | None = None

    @classmethod
    def from_motors(
        cls,
        robot: Robot,
        motors: MotorBank,
        viscous: float | FloatArray = 0.0,
        coulomb: float | FloatArray = 0.0,
    ) -> ElectricModel:
        """The model of ``motors`` driving the active joints of ``robot``, with joint friction
        (scalars apply to every joint)."""
        n = motors.n
        return cls(
            joint_names=tuple(robot.joint_names),
            km_r=_frozen(motors.Km / motors.r, n),
            b_r2=_frozen(motors.B / motors.r**2, n),
            kb_r=_frozen(motors.Kb / motors.r, n),
            resistance=_frozen(motors.R, n),
            inv_inductance=_frozen(1.0 / motors.L, n),
            inductance=_frozen(motors.L, n),
            viscous=_frozen(viscous, n),
            coulomb=_frozen(coulomb, n),
            armature=_frozen(motors.reflected_inertia, n),
            v_max=_frozen(motors.v_max, n),
            lower=_frozen(robot.lower_limits, n),
            upper=_frozen(robot.upper_limits, n),
            gear=_frozen(motors.r, n),
            thermal=motors.thermal,
            limits=motors.limits,
            cogging=motors.cogging,
            lugre=motors.lugre,
        )

    @property
    def n(self) -> int:
        """Number of driven joints."""
        return len(self.joint_names)

    # --- the model's pieces, in numpy (the compiled kernels compute the same) -----------------

    def amplifier(self, v: FloatArray) -> FloatArray:
        """Commanded voltage -> applied voltage, clipped to ``±v_max`` [V]: the compiled
        amplifier itself (:func:`voltarm.kernels.amplifier.amplify`), as every loop applies it."""
        return amplify(np.ascontiguousarray(v, dtype=float), self._v_max_kernel)

    @cached_property
    def _v_max_kernel(self) -> FloatArray:
        # a writable copy: numba compiles a read-only array as another type
        return np.array(self.v_max, dtype=float)

    def friction(self, qd: FloatArray) -> FloatArray:
        """Joint friction torque ``viscous qd + coulomb tanh(qd / eps)`` [N m or N]."""
        return self.viscous * qd + self.coulomb * np.tanh(qd / self.friction_eps)

    @property
    def state_blocks(self) -> tuple[str, ...]:
        """The state's blocks of n, in order: ``q, qd, I``, then ``T`` with the winding
        temperatures [°C] (``motors.thermal``), ``Th`` with the housings' (two thermal nodes)
        and ``z`` with the bristle deflections [rad, at the motor shafts] (``motors.lugre``)."""
        th = self.thermal
        heat = () if th is None else ("T", "Th") if th.two_node else ("T",)
        return ("q", "qd", "I", *heat) + ("z",) * (self.lugre is not None)

    @property
    def blocks(self) -> int:
        """Blocks of n in the state (:attr:`state_blocks`)."""
        return len(self.state_blocks)

    def block(self, x: FloatArray, name: str) -> FloatArray | None:
        """The block ``name`` of :attr:`state_blocks` in x, or None when the state has none (a
        ``3 n`` state, as the linearised loop's, has only ``q, qd, I``)."""
        blocks = self.state_blocks
        if name not in blocks or x.shape[0] < (blocks.index(name) + 1) * self.n:
            return None
        start = blocks.index(name) * self.n
        return x[start : start + self.n]

    def winding_resistance(self, temperature: FloatArray | None) -> FloatArray:
        """``R(T)`` [ohm] (``R`` itself without the thermal model)."""
        if self.thermal is None or temperature is None:
            return self.resistance
        return self.thermal.winding_resistance(self.resistance, temperature)

    def motor_torque(self, current: FloatArray) -> FloatArray:
        """The drive's torque at the joint, ``Km I / r``, with ``Km I`` within the torque
        limit [N m or N]."""
        if self.limits is None:
            return self.km_r * current
        assert self.gear is not None
        return np.clip(self.km_r * current, -self.limits.torque / self.gear,
                       self.limits.torque / self.gear)  # fmt: skip

    def joint_torque(
        self,
        qd: FloatArray,
        current: FloatArray,
        q: FloatArray | None = None,
        bristle: FloatArray | None = None,
        h_mean: float = 0.0,
    ) -> FloatArray:
        """Torque the drive applies to the joints: ``Km I / r - B qd / r^2 - friction``; with
        cogging (which needs ``q``) ``+ cogging(q / r) / r``; with LuGre friction (which needs
        the bristle deflections) ``- F / r``, F the torque at the shaft averaged over a step
        of ``h_mean`` (0: the instantaneous torque; :meth:`~voltarm.actuators.lugre.LuGre.
        mean_torque`)."""
        tau = self.motor_torque(current) - self.b_r2 * qd - self.friction(qd)
        if self.cogging is not None and q is not None:
            assert self.gear is not None
            tau = tau + self.cogging.torque(q / self.gear) / self.gear
        if self.lugre is not None and bristle is not None:
            assert self.gear is not None
            tau = tau - self.lugre.mean_torque(bristle, qd / self.gear, h_mean) / self.gear
        return tau

    def current_rate(
        self, u: FloatArray, qd: FloatArray, current: FloatArray,
        temperature: FloatArray | None = None,
    ) -> FloatArray:  # fmt: skip
        """``dI/dt = (u - R(T) I - Kb qd / r) / L`` for the circuit input ``u = v - phi``; with
        the drive's limits, clipped to ``±current_rate`` and held at 0 where ``|I|`` is at the
        current limit and would grow (the drive lowers its voltage)."""
        res = self.winding_resistance(temperature)
        rate = (u - res * current - self.kb_r * qd) * self.inv_inductance
        if self.limits is None:
            return rate
        lim = self.limits
        rate = np.clip(rate, -lim.current_rate, lim.current_rate)
        held = ((current >= lim.current) & (rate > 0)) | ((current <= -lim.current) & (rate < 0))
        return np.where(held, 0.0, rate)

    def temperature_rate(
        self, current: FloatArray, temperature: FloatArray, housing: FloatArray | None = None
    ) -> FloatArray:
        """``dT/dt`` of the windings [K/s] (:meth:`voltarm.actuators.thermal.Thermal.rate`;
        ``housing``: the housings' temperatures, with two nodes)."""
        assert self.thermal is not None
        return self.thermal.rate(self.resistance, temperature, current, housing)

    def limit_violation(self, q: FloatArray, check_limits: bool = True) -> int | None:
        """The first joint outside its limits by more than the tolerance, or None."""
        if not check_limits:
            return None
        tol = self.limit_tolerance
        out = np.flatnonzero((q < self.lower - tol) | (q > self.upper + tol))
        return int(out[0]) if out.size else None

    def describe_state(self, idx: Sequence[int] | FloatArray, limit: int = 6) -> str:
        """Name state entries for messages: ``"q[joint1], I[joint3]"``."""
        n = self.n
        parts = []
        for i in list(np.asarray(idx, dtype=int).reshape(-1))[:limit]:
            block, j = divmod(int(i), n)
            parts.append(f"{self.state_blocks[block]}[{self.joint_names[j]}]")
        return ", ".join(parts)

    def drive(self) -> Drive:
        """The coefficients as the compiled kernels take them (writable C-contiguous float64
        copies: numba compiles read-only arrays as another type)."""
        n = self.n
        th, lim = self.thermal, self.limits
        inf = np.full(n, np.inf)
        zero = np.zeros(n)
        if th is not None:
            stop = np.inf if th.stop_above is None else float(th.stop_above)
            heat = (th.tempcoef, th.reftemp, th.ambient, 1.0 / th.capacitance,
                    1.0 / th.timeconst, np.full(n, stop))  # fmt: skip
        else:
            heat = (zero, zero, zero, zero, zero, inf)
        if lim is not None:
            assert self.gear is not None
            bounds = (lim.torque / self.gear, lim.current, lim.current_rate)
        else:
            bounds = (inf, inf, inf)
        cog = self.cogging
        if cog is not None:
            assert self.gear is not None
            cogs = (cog.amplitude / self.gear, cog.poles / self.gear, cog.phase)
        else:
            cogs = (zero, zero, zero)
        lg = self.lugre
        if lg is not None:
            lugre = (lg.stiffness, lg.damping, lg.coulomb, lg.static, lg.stribeck)
        else:
            lugre = (zero, zero, zero + 1.0, zero + 1.0, zero + 1.0)
        two = th is not None and th.two_node
        if two:
            assert th is not None and th.housing_resistance is not None
            assert th.housing_capacitance is not None
            housing = (1.0 / (th.resistance * th.housing_capacitance),
                       1.0 / (th.housing_resistance * th.housing_capacitance))  # fmt: skip
        else:
            housing = (zero, zero)
        flags = np.array([int(th is not None), int(lim is not None), int(cog is not None),
                          int(lg is not None), int(two)], dtype=np.int64)  # fmt: skip
        inv_r = zero + 1.0 if self.gear is None else 1.0 / self.gear
        return Drive(  # type: ignore[call-arg]
            *(np.array(a, dtype=float) for a in (
                self.km_r, self.b_r2, self.kb_r, self.resistance, self.inv_inductance,
                self.viscous, self.coulomb,
            )),
            flags,
            *(np.array(a, dtype=float) for a in (*heat, *bounds, *cogs, inv_r, *lugre,
                                                 *housing)),
        )  # fmt: skip
