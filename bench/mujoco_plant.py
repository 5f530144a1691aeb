"""MuJoCo's ``dcmotor`` actuator as a drop-in plant for voltarm's loop (benchmarks only).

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
from voltarm.robot import Robot

FloatArray = np.ndarray


def _quat(R: np.ndarray) -> str:
    q = pin.Quaternion(R)
    return f"{q.w:.17g} {q.x:.17g} {q.y:.17g} {q.z:.17g}"


def _vec(v: np.ndarray) -> str:
    return " ".join(f"{x:.17g}" for x in v)


def mjcf(robot: Robot, motors: MotorBank, timestep: float) -> str:
    """The MJCF text of the electrically driven arm."""
    model = robot.model
    children: dict[int, list[int]] = {}
    for jid in range(1, model.njoints):
        children.setdefault(model.parents[jid], []).append(jid)

    def body(jid: int, indent: str) -> str:
        joint = model.joints[jid]
        short = joint.shortname().replace("JointModel", "")
        kind = "hinge" if short.startswith("R") else "slide"
        if short in ("RX", "RY", "RZ", "PX", "PY", "PZ"):
            axis = {"X": [1, 0, 0], "Y": [0, 1, 0], "Z": [0, 0, 1]}[short[1]]
        else:
            axis = list(joint.extract().axis)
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
        f'damping="{motors.B[i]:.17g}"/>\n'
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
    """The plant interface :func:`voltarm.sim.simulate` uses, backed by MuJoCo (in the Python
    loop: there is no compiled model for voltarm's compiled loop)."""

    kernel_model = None

    def __init__(self, robot: Robot, motors: MotorBank, sampling_period: float, substeps: int):
        self.robot = robot
        self.motors = motors
        self.n = robot.nv
        self.xml = mjcf(robot, motors, sampling_period / substeps)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        # dcmotor computes its force from the current at the end of the step ("actearly"); the
        # continuous model of docs/model.md uses the present current, as voltarm does.
        self.model.actuator_actearly[:] = 0
        self.data = mujoco.MjData(self.model)
        self.substeps = substeps
        assert self.model.nu == self.n and self.model.na == self.n, "one current state per motor"
        self._lo, self._hi = robot.lower_limits, robot.upper_limits
        self._vmax = np.array(motors.v_max)

    def check_state(self, x: FloatArray) -> FloatArray:
        """Load the state into MuJoCo (qpos, qvel, act = current) and return it."""
        n = self.n
        x = np.asarray(x, dtype=float)
        d = self.data
        d.qpos[:] = x[:n]
        d.qvel[:] = x[n : 2 * n]
        d.act[:] = x[2 * n :]
        mujoco.mj_forward(self.model, d)
        return x

    def _describe(self, idx: FloatArray) -> str:
        return f"state entries {list(idx)}"

    def advance(
        self, x: FloatArray, v: FloatArray, phi: FloatArray, dt: float, substeps: int,
        check_limits: bool = True,
    ) -> tuple[FloatArray, int]:  # fmt: skip
        """One sampling period: clip, subtract the disturbance, ``mj_step`` x substeps."""
        d = self.data
        d.ctrl[:] = np.minimum(np.maximum(v, -self._vmax), self._vmax) - phi
        mujoco.mj_step(self.model, d, substeps)
        x_new = np.concatenate((d.qpos, d.qvel, d.act))
        if not np.isfinite(x_new).all():
            return x_new, 1
        q = x_new[: self.n]
        if check_limits and (np.any(q < self._lo - 1e-9) or np.any(q > self._hi + 1e-9)):
            return x_new, 2
        return x_new, 0
