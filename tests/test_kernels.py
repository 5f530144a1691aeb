"""The compiled rigid-body kernels against Pinocchio's own algorithms (aba, frame Jacobian,
frame placement) on the SCARA, the UR5 and the Panda, at seeded random states."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import SCARA_URDF
from voltarm import Robot
from voltarm.kernels.rigid_body import KinematicTree, aba, frame_kinematics, spatial_inertias

ROBOTS = {
    "scara": lambda: Robot.from_urdf(SCARA_URDF, "tool0", {"joint4": 0.0}),
    "ur5": lambda: Robot.from_example_robot_data("ur5"),
    "panda": lambda: Robot.from_example_robot_data("panda"),
}


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_kernels_match_pinocchio(name: str) -> None:
    robot = ROBOTS[name]()
    model = pin.Model(robot.model)
    rng = np.random.default_rng(5)
    model.armature = rng.uniform(0.0, 2.0, model.nv)
    data = model.createData()
    tree = KinematicTree.from_pinocchio(model)
    inertia6 = spatial_inertias(tree)
    frame = model.frames[robot.frame_id]
    lo, hi = np.maximum(robot.lower_limits, -3.0), np.minimum(robot.upper_limits, 3.0)
    for _ in range(50):
        q = rng.uniform(lo, hi)
        qd = rng.normal(size=model.nv)
        tau = rng.normal(size=model.nv) * 20
        expected = pin.aba(model, data, q, qd, tau)
        got = aba(q, qd, tau, np.array(model.armature), tree.parent, tree.jtype, tree.axis,
                  tree.rot, tree.pos, inertia6, tree.gravity)  # fmt: skip
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10)
        pos, rot, J = frame_kinematics(
            q, frame.parentJoint - 1, np.array(frame.placement.rotation),
            np.array(frame.placement.translation), tree.parent, tree.jtype, tree.axis,
            tree.rot, tree.pos,
        )  # fmt: skip
        J_pin = pin.computeFrameJacobian(
            model, data, q, robot.frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(J, J_pin, atol=1e-12)
        np.testing.assert_allclose(pos, data.oMf[robot.frame_id].translation, atol=1e-12)
        np.testing.assert_allclose(rot, data.oMf[robot.frame_id].rotation, atol=1e-12)


def test_unsupported_joint_is_refused() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(ValueError, match="not supported"):
        KinematicTree.from_pinocchio(model)


@pytest.mark.parametrize(
    "config, overrides",
    [
        ("scara_sim2.yaml", []),  # exact inverse, task premise, disturbance
        ("ur5_circle.yaml", []),  # damped least squares, joint premise, null space
        ("scara_sim1.yaml", ["task={type: position, axes: xy}", "controller.alpha=0.01"]),
    ],
)
def test_compiled_controller_tick_equals_the_python_path(config: str, overrides: list) -> None:
    from conftest import CONFIGS
    from voltarm.config import load_config
    from voltarm.control import make_controller
    from voltarm.experiment import Experiment
    from voltarm.sim import simulate

    exp = Experiment.build(load_config(CONFIGS / config, ["duration=0.4", *overrides]))
    runs = {}
    for compiled in (True, False):
        ctrl = make_controller(
            "fuzzy_task_space", exp.robot, exp.motors, 1e-3, exp.loaded.controller, exp.task
        )
        if not compiled:
            ctrl._kernel = None  # the reference Python path
        assert (ctrl._kernel is not None) == compiled
        runs[compiled] = simulate(
            exp.arm, ctrl, exp.trajectory, exp.disturbances,
            duration=0.4, sampling_period=1e-3, substeps=4, x0=exp.x0,
        )  # fmt: skip
    for name in ("v_cmd", "q", "e", "ed", "edd", "s", "f", "ybar", "sigma_min"):
        np.testing.assert_allclose(runs[True][name], runs[False][name], rtol=1e-8, atol=1e-10,
                                   err_msg=name)  # fmt: skip
