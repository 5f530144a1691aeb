"""Joint kinds beyond bounded revolute and prismatic: continuous joints (against a revolute copy
of the URDF and against raw Pinocchio on the unconverted model), mimic joints, joints that move
only massless links, joints the compiled kernels do not cover, and every arm of
example-robot-data by name."""

from __future__ import annotations

import re
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from conftest import CONFIGS
from voltarm import ElectricArm, MotorBank, Robot
from voltarm.cli import main
from voltarm.config import load_config
from voltarm.control.task_pd import TaskPDController, TaskPDParams
from voltarm.errors import UnsupportedJointError
from voltarm.experiment import Experiment
from voltarm.plants import CompiledArm, PinocchioArm
from voltarm.robot import ARMS
from voltarm.robot.sources import example_robot_data_share, example_robot_urdf
from voltarm.sim import simulate
from voltarm.trajectories import Line

PENDULUM = "double_pendulum_continuous"
# A motor table written out here (docs/scara.md's motor, a lighter gear for a 0.3 kg pendulum).
MOTOR: dict[str, Any] = dict(R=1.6, L=4.8e-3, Kb=0.26, Km=0.26, J=2e-4, B=1e-3, r=0.1, v_max=40.0)


def _continuous_urdf() -> Path:
    return example_robot_urdf(PENDULUM)[0]


@pytest.fixture(scope="module")
def revolute_urdf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same URDF text with ``type="revolute"`` and limits of +-100 rad."""
    text = _continuous_urdf().read_text()
    assert text.count('type="continuous"') == 2
    text = text.replace('type="continuous"', 'type="revolute"')
    text, n = re.subn(r'lower="0"\s+upper="0"', 'lower="-100" upper="100"', text)
    assert n == 2
    path = tmp_path_factory.mktemp("pendulum") / "double_pendulum_revolute.urdf"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def raw() -> tuple[pin.Model, pin.Data]:
    """Pinocchio's own model of the continuous URDF: q = (cos, sin) per joint, nq = 4, nv = 2."""
    model = pin.buildModelFromUrdf(str(_continuous_urdf()))
    assert (model.nq, model.nv) == (4, 2)
    assert all(model.joints[j].shortname() == "JointModelRUBX" for j in (1, 2))
    return model, model.createData()


def _cos_sin(theta: np.ndarray) -> np.ndarray:
    return np.array([np.cos(theta[0]), np.sin(theta[0]), np.cos(theta[1]), np.sin(theta[1])])


def _motors(robot: Robot) -> MotorBank:
    return MotorBank.create(joint_names=robot.joint_names, **MOTOR)


# --- continuous joints -----------------------------------------------------------------------


def test_a_continuous_joint_is_a_revolute_joint_without_limits() -> None:
    robot = Robot.from_example_robot_data(PENDULUM)
    assert (robot.nq, robot.nv) == (2, 2)
    assert [j.kind for j in robot.joints] == ["continuous", "continuous"]
    assert np.all(np.isneginf(robot.lower_limits)) and np.all(np.isposinf(robot.upper_limits))
    np.testing.assert_array_equal(robot.neutral(), [0.0, 0.0])


def test_continuous_dynamics_equal_the_revolute_copy(revolute_urdf: Path) -> None:
    cont = Robot.from_urdf(_continuous_urdf(), "link2")
    rev = Robot.from_urdf(revolute_urdf, "link2")
    assert [j.kind for j in rev.joints] == ["revolute", "revolute"]
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(-9.0, 9.0, 2)  # well past +-pi
        qd = rng.normal(0.0, 3.0, 2)
        tau = rng.normal(0.0, 0.5, 2)
        np.testing.assert_allclose(cont.mass_matrix(q), rev.mass_matrix(q), rtol=1e-14, atol=0)
        np.testing.assert_allclose(cont.gravity(q), rev.gravity(q), rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(cont.coriolis(q, qd), rev.coriolis(q, qd), atol=1e-14)
        np.testing.assert_allclose(cont.task_position(q), rev.task_position(q), atol=1e-15)
        qdd_c = pin.aba(cont.model, cont.data, q, qd, tau)
        qdd_r = pin.aba(rev.model, rev.data, q, qd, tau)
        np.testing.assert_allclose(qdd_c, qdd_r, rtol=1e-13, atol=1e-12)


def test_continuous_dynamics_equal_raw_pinocchio_on_cos_sin(
    raw: tuple[pin.Model, pin.Data],
) -> None:
    model, data = raw
    robot = Robot.from_example_robot_data(PENDULUM)
    fid = model.getFrameId("link2")
    rng = np.random.default_rng(6)
    for _ in range(50):
        q = rng.uniform(-9.0, 9.0, 2)
        qd = rng.normal(0.0, 3.0, 2)
        tau = rng.normal(0.0, 0.5, 2)
        qc = _cos_sin(q)
        M = pin.crba(model, data, qc)
        M = np.triu(M) + np.triu(M, 1).T
        g = pin.computeGeneralizedGravity(model, data, qc)
        c = pin.nonLinearEffects(model, data, qc, qd) - g
        np.testing.assert_allclose(robot.mass_matrix(q), M, rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(robot.gravity(q), g, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(robot.coriolis(q, qd), c, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(
            pin.aba(robot.model, robot.data, q, qd, tau), pin.aba(model, data, qc, qd, tau),
            rtol=1e-12, atol=1e-11,
        )  # fmt: skip
        pin.framesForwardKinematics(model, data, qc)
        np.testing.assert_allclose(robot.task_position(q), data.oMf[fid].translation, atol=1e-15)


def _raw_rk4(
    model: pin.Model, data: pin.Data, motors: MotorBank, x: np.ndarray, u: np.ndarray, h: float,
    steps: int,
) -> np.ndarray:  # fmt: skip
    """The electric arm's RK4 written here on the unconverted model: the state holds the angles,
    Pinocchio gets (cos, sin); rotor inertia J / r^2 as armature (docs/model.md)."""
    model = pin.Model(model)  # the fixture's model keeps no armature
    data = model.createData()
    model.armature = np.array(motors.J / motors.r**2)
    km_r, b_r2, kb_r = motors.Km / motors.r, motors.B / motors.r**2, motors.Kb / motors.r

    def f(y: np.ndarray) -> np.ndarray:
        q, qd, i = y[:2], y[2:4], y[4:]
        qdd = pin.aba(model, data, _cos_sin(q), qd, km_r * i - b_r2 * qd)
        return np.concatenate([qd, qdd, (u - motors.R * i - kb_r * qd) / motors.L])

    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def _voltage(t: float) -> np.ndarray:
    return np.array([6.0 * np.sin(4.0 * t) + 2.0, -5.0 * np.cos(3.0 * t)])


@pytest.mark.parametrize("backend", ["compiled", "pinocchio"])
def test_a_simulated_motion_equals_the_revolute_copy_and_raw_pinocchio(
    backend: str, revolute_urdf: Path, raw: tuple[pin.Model, pin.Data]
) -> None:
    cont = Robot.from_example_robot_data(PENDULUM)
    rev = Robot.from_urdf(revolute_urdf, "link2")
    motors = _motors(cont)
    arm_c = ElectricArm(cont, motors, backend=backend)
    arm_r = ElectricArm(rev, motors, backend=backend)
    assert arm_c.backend == backend
    assert isinstance(arm_c, CompiledArm) == (backend == "compiled")
    T, sub = 1e-3, 4
    x_c = x_r = arm_c.initial_state([0.4, -1.0], [2.0, 0.0])
    x_raw = x_c.copy()
    model, data = raw
    for k in range(400):
        v = _voltage(k * T)
        x_c, status = arm_c.advance(x_c, v, np.zeros(2), T, sub)
        assert status == 0  # no limits to leave
        x_r = arm_r.integrate(x_r, v, np.zeros(2), T, sub)
        x_raw = _raw_rk4(
            model, data, motors, x_raw, np.clip(v, -motors.v_max, motors.v_max), T / sub, sub
        )
    np.testing.assert_allclose(x_c, x_r, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(x_c, x_raw, rtol=1e-9, atol=1e-9)
    assert np.all(np.abs(x_c[2:4]) > 0.1)  # it moved


def test_a_joint_winds_past_pi(raw: tuple[pin.Model, pin.Data]) -> None:
    """Constant voltage on joint 1: the angle runs past pi and 2 pi, the state stays the angle,
    the check of limits never stops it, and the physics is the raw model's at (cos, sin)."""
    robot = Robot.from_example_robot_data(PENDULUM)
    motors = _motors(robot)
    model, data = raw
    for backend in ("compiled", "pinocchio"):
        arm = ElectricArm(robot, motors, backend=backend)
        x = x_raw = arm.initial_state([3.0, 0.0])
        v = np.array([40.0, 0.0])  # the amplifier's limit: about 15 rad/s without load
        for _ in range(400):
            x, status = arm.advance(x, v, np.zeros(2), 1e-3, 4, check_limits=True)
            assert status == 0
            x_raw = _raw_rk4(model, data, motors, x_raw, v, 2.5e-4, 4)
        assert x[0] > 2.0 * np.pi + 1.0  # wound more than one turn from 3 rad
        np.testing.assert_allclose(x, x_raw, rtol=1e-9, atol=1e-9)
        # the same pose one turn back
        q = x[:2]
        np.testing.assert_allclose(
            robot.task_position(q), robot.task_position(q - [2 * np.pi, 0]), atol=1e-12
        )


def test_locking_a_continuous_joint(raw: tuple[pin.Model, pin.Data]) -> None:
    model, data = raw
    fid = model.getFrameId("link2")
    for value in (2.5, 4.0, -7.0):  # inside and past +-pi: there are no limits
        robot = Robot.from_urdf(_continuous_urdf(), "link2", {"joint1": value})
        assert robot.joint_names == ["joint2"] and robot.joints[0].kind == "continuous"
        for q2 in (-4.0, 0.3, 5.0):
            qc = _cos_sin(np.array([value, q2]))
            g = pin.computeGeneralizedGravity(model, data, qc)
            M = pin.crba(model, data, qc)
            np.testing.assert_allclose(robot.gravity(np.array([q2])), g[1:], atol=1e-15)
            np.testing.assert_allclose(robot.mass_matrix(np.array([q2])), M[1:, 1:], atol=1e-16)
            pin.framesForwardKinematics(model, data, qc)
            np.testing.assert_allclose(
                robot.task_position(np.array([q2])), data.oMf[fid].translation, atol=1e-15
            )


def test_geometry_attaches_to_the_converted_and_the_locked_model(
    raw: tuple[pin.Model, pin.Data],
) -> None:
    model, data = raw
    share = str(example_robot_data_share())
    raw_geom = pin.buildGeomFromUrdf(
        model, str(_continuous_urdf()), pin.GeometryType.VISUAL, package_dirs=[share]
    )
    raw_gdata = raw_geom.createData()
    theta = np.array([2.2, -3.9])
    pin.updateGeometryPlacements(model, data, raw_geom, raw_gdata, _cos_sin(theta))
    truth = {g.name: raw_gdata.oMg[i] for i, g in enumerate(raw_geom.geometryObjects)}
    for robot, q in (
        (Robot.from_example_robot_data(PENDULUM), theta),
        (Robot.from_urdf(_continuous_urdf(), "link2", {"joint1": theta[0]}), theta[1:]),
    ):
        geom = robot.geometry("visual")
        assert geom.ngeoms == raw_geom.ngeoms
        gdata = geom.createData()
        pin.updateGeometryPlacements(robot.model, robot.data, geom, gdata, q)
        for i, g in enumerate(geom.geometryObjects):
            np.testing.assert_allclose(
                gdata.oMg[i].homogeneous, truth[g.name].homogeneous, atol=1e-14, err_msg=g.name
            )


def test_the_kinova_runs_on_the_compiled_path() -> None:
    robot = Robot.from_example_robot_data("kinova")
    kinds = {j.name: j.kind for j in robot.joints}
    assert robot.nv == robot.nq == 6
    assert [n[-1] for n, k in kinds.items() if k == "continuous"] == ["1", "4", "6"]
    overrides = [
        "robot={name: kinova, initial: {q: [0.0, 3.6, 1.2, 0.5, 1.8, 0.0]}}",
        "motors=null", "task={type: position}", "trajectory.relative=true",
        "trajectory.radius=0.02", "controller.alpha=0.02", "controller.premise=joint",
        "controller.inverse=dls", "controller.damping=0.01", "duration=0.3",
    ]  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fallback warning
        exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", overrides))
        result = exp.run()
    assert exp.arm.backend == "compiled" and isinstance(exp.arm, CompiledArm)
    assert result.completed and len(result) == 300
    assert result.meta["loop"] == "compiled" and result.meta["plant_backend"] == "compiled"
    assert np.all(np.isfinite(result["q"]))


# --- mimic joints ----------------------------------------------------------------------------

_BODY = """<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/>
      <inertia ixx="0.001" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>"""


def _link(name: str, mass: float | None = 1.0, x: float = 0.1) -> str:
    body = "" if mass is None else _BODY.format(x=x, m=mass)
    return f'<link name="{name}">{body}</link>'


def _joint(name: str, parent: str, child: str, kind: str = "revolute", extra: str = "") -> str:
    limit = '<limit lower="-2" upper="2" effort="10" velocity="2"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>{limit}{extra}</joint>'
    )


def _write(tmp_path: Path, name: str, *parts: str) -> Path:
    path = tmp_path / f"{name}.urdf"
    path.write_text(f'<robot name="{name}">' + "\n".join(parts) + "</robot>")
    return path


def _mimic_urdf(tmp_path: Path) -> Path:
    return _write(
        tmp_path, "mimic",
        _link("base", None), _link("a"), _link("b"), _link("tip", None),
        _joint("lead", "base", "a"),
        _joint("follow", "a", "b", extra='<mimic joint="lead" multiplier="-0.5" offset="0.1"/>'),
        _joint("tip_joint", "b", "tip", "fixed"),
    )  # fmt: skip


def test_an_active_mimic_joint_is_refused(tmp_path: Path) -> None:
    with pytest.raises(UnsupportedJointError) as info:
        Robot.from_urdf(_mimic_urdf(tmp_path), "tip")
    msg = str(info.value)
    assert "'follow' mimics joint 'lead'" in msg and "multiplier -0.5, offset 0.1" in msg
    assert "locked_joints: {follow: value}" in msg


def test_a_locked_mimic_joint_is_fine(tmp_path: Path) -> None:
    robot = Robot.from_urdf(_mimic_urdf(tmp_path), "tip", {"follow": 0.3})
    assert robot.joint_names == ["lead"]
    # the tip: 0.2 along x after `lead`, then 0.2 turned by 0.3 rad, then 0.2 more
    q = np.array([0.5])
    expected = 0.2 * np.array([np.cos(0.5), np.sin(0.5), 0.0]) + 0.2 * np.array(
        [np.cos(0.8), np.sin(0.8), 0.0]
    )
    np.testing.assert_allclose(robot.task_position(q), expected + np.array([0.2, 0, 0]), atol=1e-15)
    ElectricArm(robot, MotorBank.for_effort_limits(robot.joint_names, [10.0]))


def test_panda_fingers_mimic_but_are_locked() -> None:
    desc = yourdfpy.URDF.load(str(example_robot_urdf("panda")[0]), build_scene_graph=False,
                              load_meshes=False)  # fmt: skip
    assert {j.name for j in desc.robot.joints if j.mimic is not None} == {"panda_finger_joint2"}
    assert Robot.from_example_robot_data("panda").nv == 7


# --- massless moving links -------------------------------------------------------------------


def test_a_joint_that_moves_only_massless_links_is_refused_by_the_plant(tmp_path: Path) -> None:
    path = _write(
        tmp_path, "massless",
        _link("base", None), _link("arm"), _link("wrist", None), _link("tool0", None),
        _joint("shoulder", "base", "arm"), _joint("roll", "arm", "wrist"),
        _joint("flange", "wrist", "tool0", "fixed"),
    )  # fmt: skip
    robot = Robot.from_urdf(path, "tool0")  # kinematics need no mass
    assert robot.nv == 2
    bank = MotorBank.for_effort_limits(robot.joint_names, [10.0, 10.0])
    with pytest.raises(UnsupportedJointError) as info:
        ElectricArm(robot, bank)
    msg = str(info.value)
    assert "joint 'roll' moves only massless links ('wrist', 'tool0' have no <inertial>)" in msg
    assert "add an <inertial> to link 'wrist'" in msg and "locked_joints: {roll: value}" in msg
    locked = Robot.from_urdf(path, "tool0", {"roll": 0.0})
    ElectricArm(locked, MotorBank.for_effort_limits(locked.joint_names, [10.0]))


def test_a_massless_link_that_carries_mass_is_fine(tmp_path: Path) -> None:
    path = _write(
        tmp_path, "carrier",
        _link("base", None), _link("hub", None), _link("arm", 2.0), _link("tool0", None),
        _joint("yaw", "base", "hub"), _joint("pitch", "hub", "arm"),
        _joint("flange", "arm", "tool0", "fixed"),
    )  # fmt: skip
    robot = Robot.from_urdf(path, "tool0")
    arm = ElectricArm(robot, MotorBank.for_effort_limits(robot.joint_names, [10.0, 10.0]))
    D = robot.mass_matrix(np.array([0.0, 0.4]))
    assert np.all(np.diag(D) > 0)
    assert np.all(np.isfinite(arm.derivative(arm.initial_state([0.1, 0.2]), np.ones(2), 0 * D[0])))


# --- joints the compiled kernels do not cover -------------------------------------------------


def _helical_robot(tmp_path: Path) -> Robot:
    """A hand-built Pinocchio model: a revolute joint, then a helical one (a screw, 1 DOF)."""
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "base_yaw")
    model.appendBodyToJoint(j1, pin.Inertia(2.0, np.array([0.2, 0, 0]), np.diag([0.01] * 3)),
                            pin.SE3.Identity())  # fmt: skip
    placement = pin.SE3(np.eye(3), np.array([0.4, 0.0, 0.0]))
    j2 = model.addJoint(j1, pin.JointModelHelicalUnaligned(np.array([0.0, 0.0, 1.0]), 0.05),
                        placement, "screw")  # fmt: skip
    model.appendBodyToJoint(j2, pin.Inertia(1.0, np.array([0.1, 0, 0]), np.diag([0.005] * 3)),
                            pin.SE3.Identity())  # fmt: skip
    model.addFrame(pin.Frame("tip", j2, 0, pin.SE3(np.eye(3), np.array([0.2, 0, 0])),
                             pin.FrameType.OP_FRAME))  # fmt: skip
    model.lowerPositionLimit = np.array([-3.0, -3.0])
    model.upperPositionLimit = np.array([3.0, 3.0])
    model.effortLimit = np.array([10.0, 10.0])
    return Robot(model, "tip", urdf_path=tmp_path / "hand-built.urdf")


def test_a_joint_the_kernels_do_not_cover_takes_the_pinocchio_path(tmp_path: Path) -> None:
    robot = _helical_robot(tmp_path)
    assert [j.kind for j in robot.joints] == ["revolute", "helicalunaligned"]
    motors = MotorBank.for_effort_limits(robot.joint_names, [10.0, 10.0])
    with pytest.warns(RuntimeWarning, match=r"joint 'screw' is a JointModelHelicalUnaligned"):
        arm = ElectricArm(robot, motors)
    assert arm.backend == "pinocchio" and isinstance(arm, PinocchioArm)
    assert "Pinocchio backend instead of the compiled one" in arm.backend_reason
    # its derivative is Pinocchio's ABA with the rotors as armature (docs/model.md)
    x = arm.initial_state([0.3, -0.7], [0.5, 1.0], [1.0, -2.0])
    model = pin.Model(robot.model)
    model.armature = np.array(motors.J / motors.r**2)
    tau = motors.Km / motors.r * x[4:] - motors.B / motors.r**2 * x[2:4]
    qdd = pin.aba(model, model.createData(), x[:2], x[2:4], tau)
    np.testing.assert_allclose(arm.derivative(x, np.zeros(2), np.zeros(2))[2:4], qdd, rtol=1e-14)
    ctrl = TaskPDController(robot, motors, 1e-3, TaskPDParams(damping=0.01))
    start = robot.task_position(x[:2])
    line = Line(start, start + np.array([0.0, 0.01, 0.0]), 0.05)
    result = simulate(arm, ctrl, line, duration=0.05, sampling_period=1e-3, substeps=4, x0=x)
    assert result.completed and result.meta["loop"] == "python"
    assert result.meta["plant_backend"] == "pinocchio"
    assert "'screw'" in result.meta["plant_backend_reason"]


# --- every arm of example-robot-data ---------------------------------------------------------


def _movable_joints(path: Path) -> list[str]:
    """Non-fixed joints, read with yourdfpy (not Pinocchio)."""
    desc = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    return [j.name for j in desc.robot.joints if j.type != "fixed"]


def _robots_table() -> dict[str, tuple[int, str]]:
    res = subprocess.run(
        [sys.executable, "-m", "voltarm.cli", "robots"], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    rows = {}
    for line in res.stdout.splitlines()[1:]:
        if line.strip() and not line.startswith("use"):
            name, dof, frame = line.split()[:3]
            rows[name] = (int(dof), frame)
    return rows


def test_every_listed_arm_loads_with_its_task_frame_and_the_dof_the_cli_prints() -> None:
    table = _robots_table()
    assert set(table) == set(ARMS) and len(ARMS) >= 20
    for name, entry in ARMS.items():
        robot = Robot.from_example_robot_data(name)
        path = example_robot_urdf(name)[0]
        movable = _movable_joints(path)
        active = [j for j in (entry.arm or movable) if j not in entry.locked_joints]
        assert sorted(robot.joint_names) == sorted(active), name
        assert robot.nq == robot.nv == len(active), name
        assert table[name] == (robot.nv, entry.end_effector), name
        assert robot.model.existFrame(entry.end_effector), name
        assert np.all(np.isfinite(robot.task_position(robot.neutral()))), name
        robot.check_inertia()  # every arm can be simulated


@pytest.mark.parametrize("name", ["ur5", "kinova", "pr2_left"])
def test_info_takes_a_robot_name(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", name]) == 0
    out = capsys.readouterr().out
    robot = Robot.from_example_robot_data(name)
    assert f"active     {robot.nv} joints" in out and f"task frame {robot.end_effector}" in out
    if name != "ur5":
        assert "continuous" in out and "-inf" in out


def test_a_multi_dof_joint_is_refused_with_advice_that_can_be_followed(tmp_path: Path) -> None:
    urdf = tmp_path / "planar.urdf"
    urdf.write_text(
        '<robot name="p"><link name="base"/>'
        '<joint name="slide" type="planar"><parent link="base"/><child link="a"/>'
        '<axis xyz="0 0 1"/></joint><link name="a"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        "</robot>"
    )
    with pytest.raises(
        UnsupportedJointError, match=r"'slide' is a JointModelPlanar.*type=\"fixed\""
    ):
        Robot.from_urdf(urdf, "a")
    with pytest.raises(UnsupportedJointError, match=r"cannot lock joint 'slide'.*type=\"fixed\""):
        Robot.from_urdf(urdf, "a", {"slide": 0.0})
