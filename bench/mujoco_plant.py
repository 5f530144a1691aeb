"""MuJoCo's ``dcmotor`` actuator as a third :class:`voltarm.plants.Plant` (benchmarks only).

It implements the public protocol and nothing else, so :func:`voltarm.sim.simulate` runs it in
the Python loop (it is not a :class:`~voltarm.plants.CompiledPlant`). The amplifier, the limit
tolerance and the state names come from the same :class:`~voltarm.plants.ElectricModel` as
voltarm's own plants.

The MJCF is written from the same Pinocchio model and motor table voltarm simulates: one body per
joint (placement, axis, mass, COM and inertia from the model), no geometry (so no contacts), no
joint limits, and on every joint a ``dcmotor`` with resistance, inductance (the armature current
is MuJoCo's activation state), motor constants, gear ``1 / r``, rotor armature and damping.
Integration is MuJoCo's RK4 at the same step.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from voltarm.actuators import MotorBank
from voltarm.errors import MotorParameterError, StateError, UnsupportedJointError
from voltarm.plants import ElectricModel, PlantDescription
from voltarm.robot import Robot
from voltarm.robot.joints import classify_joint
from voltarm.status import Status

FloatArray = np.ndarray


def _quat(R: np.ndarray) -> str:
    q = pin.Quaternion(R)
    return f"{q.w:.17g} {q.x:.17g} {q.y:.17g} {q.z:.17g}"


def _vec(v: np.ndarray) -> str:
    return " ".join(f"{x:.17g}" for x in v)


def _limit(value: float) -> str:
    return "0" if not np.isfinite(value) else f"{value:.17g}"  # MuJoCo's 0: no limit


def _attribute(name: str, values: tuple[float, ...]) -> str:
    return f' {name}="' + " ".join(f"{v:.17g}" for v in values) + '"'


def _extras(motors: MotorBank, i: int) -> str:
    """The ``thermal``, ``saturation``, ``cogging`` and ``lugre`` attributes of motor i
    (MuJoCo's keys, in order)."""
    out = ""
    th = motors.thermal
    if th is not None:
        values = (th.resistance[i], th.capacitance[i], 0.0, th.tempcoef[i], th.reftemp[i],
                  th.ambient[i])  # fmt: skip
        out += _attribute("thermal", values)
    lim = motors.limits
    if lim is not None:
        bounds = (lim.torque[i], lim.current[i], lim.current_rate[i])
        out += ' saturation="' + " ".join(_limit(v) for v in bounds) + '"'
    cog = motors.cogging
    if cog is not None:
        out += _attribute("cogging", (cog.amplitude[i], cog.poles[i], cog.phase[i]))
    lg = motors.lugre
    if lg is not None:
        out += _attribute("lugre", (lg.stiffness[i], lg.damping[i], lg.coulomb[i],
                                    lg.static[i], lg.stribeck[i]))  # fmt: skip
    return out


def mjcf(robot: Robot, motors: MotorBank, timestep: float) -> str:
    """The MJCF text of the electrically driven arm."""
    model = robot.model
    children: dict[int, list[int]] = {}
    for jid in range(1, model.njoints):
        children.setdefault(model.parents[jid], []).append(jid)

    def body(jid: int, indent: str) -> str:
        jc = classify_joint(model.joints[jid])
        if not jc.is_axial:
            raise UnsupportedJointError(
                f"joint {model.names[jid]!r} ({jc.short_name}): this MuJoCo model has hinges "
                "and slides only"
            )
        kind = "hinge" if jc.kind == "revolute" else "slide"
        axis = list(jc.axis)  # type: ignore[arg-type]
        M = model.jointPlacements[jid]
        inertia = model.inertias[jid]
        inert = np.array(inertia.inertia) + 1e-8 * np.eye(3)  # MuJoCo wants it positive definite
        full = _vec(inert[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])
        mass = max(float(inertia.mass), 1e-8)
        inner = "".join(body(c, indent + "  ") for c in children.get(jid, []))
        place = f'pos="{_vec(M.translation)}" quat="{_quat(M.rotation)}"'
        joint_xml = f'name="{model.names[jid]}" type="{kind}" axis="{_vec(np.array(axis))}"'
        inertial = f'pos="{_vec(inertia.lever)}" mass="{mass:.17g}" fullinertia="{full}"'
        return (
            f'{indent}<body name="b{jid}" {place}>\n'
            f"{indent}  <joint {joint_xml}/>\n"
            f"{indent}  <inertial {inertial}/>\n"
            f"{inner}{indent}</body>\n"
        )

    tree = "".join(body(c, "    ") for c in children.get(0, []))
    actuators = "".join(
        f'    <dcmotor joint="{name}" gear="{1.0 / motors.r[i]:.17g}" '
        f'resistance="{motors.R[i]:.17g}" motorconst="{motors.Km[i]:.17g} {motors.Kb[i]:.17g}" '
        f'inductance="{motors.L[i]:.17g} 0" armature="{motors.J[i]:.17g}" '
        f'damping="{motors.B[i]:.17g}"{_extras(motors, i)}/>\n'
        for i, name in enumerate(robot.joint_names)
    )
    g = np.array(model.gravity.linear)
    return (
        "<mujoco>\n"
        f'  <option timestep="{timestep:.17g}" integrator="RK4" gravity="{_vec(g)}"/>\n'
        f"  <worldbody>\n{tree}  </worldbody>\n"
        f"  <actuator>\n{actuators}  </actuator>\n"
        "</mujoco>\n"
    )


class MujocoArm:
    """A :class:`voltarm.plants.Plant` backed by MuJoCo's ``dcmotor`` (state ``[q, qd, I]``:
    qpos, qvel and the actuators' activation, the armature current; with the motors' thermal
    model and LuGre friction ``[q, qd, I, T, z]``, T the winding temperature [°C] and z the
    bristle deflection [rad], stored per actuator in MuJoCo's order, temperature (its rise
    above ambient), bristle, current).

    Where MuJoCo's ``dcmotor`` differs from voltarm's motor on purpose (docs/model.md): its
    current limit (``saturation`` current) bounds the torque ``K I`` and not the current; its
    electrical time constant ``L / R`` is fixed, so its inductance grows with the winding's
    resistance, ``L R(T) / R``; it uses one constant ``K = sqrt(Km Kb)``."""

    def __init__(self, robot: Robot, motors: MotorBank, sampling_period: float, substeps: int):
        self.robot = robot
        self.motors = motors
        self.n = robot.nv
        self.electric = ElectricModel.from_motors(robot, motors)
        if motors.thermal is not None and motors.thermal.two_node:
            raise MotorParameterError("motors.thermal", "MuJoCo's dcmotor has one thermal node",
                                      "leave out the housing_* keys")  # fmt: skip
        self.xml = mjcf(robot, motors, sampling_period / substeps)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        # dcmotor computes its force from the current at the end of the step ("actearly"); the
        # continuous model of docs/model.md uses the present current, as voltarm does.
        self.model.actuator_actearly[:] = 0
        self.data = mujoco.MjData(self.model)
        self.sampling_period = float(sampling_period)  # its step is fixed: a FixedStepPlant
        self.substeps = substeps
        self.thermal = motors.thermal
        self.lugre = motors.lugre
        self.state_blocks = self.electric.state_blocks
        self.blocks = len(self.state_blocks)
        assert self.model.nu == self.n and self.model.na == (self.blocks - 2) * self.n
        # MuJoCo's activations per actuator, in its order: temperature, bristle, current
        per = self.blocks - 2
        self._act: dict[str, slice] = {name: slice(k, None, per) for k, name in
                     enumerate(b for b in ("T", "z", "I") if b in self.state_blocks)}  # fmt: skip

    # --- the Plant protocol -------------------------------------------------------------------

    @property
    def state_size(self) -> int:
        return self.blocks * self.n

    @property
    def description(self) -> PlantDescription:
        e = self.electric
        return PlantDescription(self.robot.name, self.robot.end_effector, e.joint_names,
                                "mujoco", "MuJoCo dcmotor (bench)",
                                tuple(float(v) for v in e.v_max))  # fmt: skip

    def split(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        n = self.n
        return x[:n], x[n : 2 * n], x[2 * n : 3 * n]

    def initial_state(
        self, q: FloatArray, qd: FloatArray | None = None, current: FloatArray | None = None
    ) -> FloatArray:
        zeros = np.zeros(self.n)
        qd = zeros if qd is None else qd
        current = zeros if current is None else current
        blocks = [np.asarray(q, dtype=float), qd, current]
        if self.thermal is not None:
            blocks.append(np.array(self.thermal.ambient))
        if self.lugre is not None:
            blocks.append(zeros)
        return self.check_state(np.concatenate(blocks))

    def check_state(self, x: FloatArray) -> FloatArray:
        """x checked, and loaded into MuJoCo's data (qpos, qvel, and per motor the activations:
        temperature rise, bristle, current)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.state_size,):
            raise StateError(f"state must have shape ({self.state_size},), got {x.shape}")
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise StateError(f"state has non-finite entries at {self.describe_state(bad)}")
        self._load(x)
        mujoco.mj_forward(self.model, self.data)
        return x

    def describe_state(self, idx: FloatArray) -> str:
        return self.electric.describe_state(idx)

    def limit_violation(self, q: FloatArray, check_limits: bool = True) -> int | None:
        return self.electric.limit_violation(q, check_limits)

    def joint_limits(self, j: int) -> tuple[float, float]:
        return float(self.electric.lower[j]), float(self.electric.upper[j])

    def amplifier(self, v: FloatArray) -> FloatArray:
        return self.electric.amplifier(v)

    def advance(
        self, x: FloatArray, v: FloatArray, phi: FloatArray, dt: float, substeps: int,
        check_limits: bool = True,
    ) -> tuple[FloatArray, int]:  # fmt: skip
        """One sampling period from x: amplifier, minus the disturbance, ``mj_step`` x
        substeps (MuJoCo's step is fixed in the model: ``dt / substeps`` must be it)."""
        d = self.data
        self._load(np.asarray(x, dtype=float))
        d.ctrl[:] = self.amplifier(v) - phi
        mujoco.mj_step(self.model, d, substeps)
        x_new = self._unload()
        if not np.isfinite(x_new).all():
            return x_new, Status.NON_FINITE_STATE
        if self.limit_violation(x_new[: self.n], check_limits) is not None:
            return x_new, Status.JOINT_LIMIT
        return x_new, Status.OK

    def _load(self, x: FloatArray) -> None:
        n, d = self.n, self.data
        d.qpos[:] = x[:n]
        d.qvel[:] = x[n : 2 * n]
        for name, where in self._act.items():  # MuJoCo's temperature is the rise above ambient
            block = self.electric.block(x, name)
            assert block is not None
            d.act[where] = block - self.thermal.ambient if name == "T" else block  # type: ignore[union-attr]

    def _unload(self) -> FloatArray:
        d = self.data
        blocks = [d.qpos.copy(), d.qvel.copy()]
        for name in self.state_blocks[2:]:
            act = d.act[self._act[name]]
            blocks.append(act + self.thermal.ambient if name == "T" else act)  # type: ignore[union-attr]
        return np.concatenate(blocks)
