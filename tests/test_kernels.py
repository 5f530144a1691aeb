"""The compiled kernels against independent references: Pinocchio's own algorithms (aba, frame
Jacobian, frame placement) on the SCARA, the UR5 and the Panda at seeded random states, and
LAPACK's SVD for the smallest singular value."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import SCARA_URDF
from voltarm import Robot
from voltarm.errors import BackendError
from voltarm.kernels.rigid_body import aba, frame_kinematics
from voltarm.kernels.task import smallest_singular_value
from voltarm.kernels.tree import KinematicTree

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
    tree = KinematicTree.from_pinocchio(model).kernel()
    frame = model.frames[robot.frame_id]
    lo, hi = np.maximum(robot.lower_limits, -3.0), np.minimum(robot.upper_limits, 3.0)
    for _ in range(50):
        q = rng.uniform(lo, hi)
        qd = rng.normal(size=model.nv)
        tau = rng.normal(size=model.nv) * 20
        expected = pin.aba(model, data, q, qd, tau)
        np.testing.assert_allclose(aba(q, qd, tau, tree), expected, rtol=1e-10, atol=1e-10)
        pos, rot, J = frame_kinematics(
            q, frame.parentJoint - 1, np.array(frame.placement.rotation),
            np.array(frame.placement.translation), tree,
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
    with pytest.raises(BackendError, match="not supported") as info:
        KinematicTree.from_pinocchio(model)
    assert info.value.joint == "ball"


@pytest.mark.parametrize("shape", [(3, 3), (2, 3), (3, 7), (6, 6), (6, 7), (7, 3)])
def test_smallest_singular_value_matches_lapack(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(11)
    for _ in range(30):
        J = rng.normal(size=shape) * rng.uniform(0.01, 3.0)
        expected = np.linalg.svd(J, compute_uv=False)[-1]
        assert smallest_singular_value(J) == pytest.approx(expected, rel=1e-12, abs=1e-15)
    # Rank-deficient: two equal rows (wide) or columns (tall) give sigma_min = 0.
    J = rng.normal(size=shape)
    if shape[0] <= shape[1]:
        J[1] = J[0]
    else:
        J[:, 1] = J[:, 0]
    assert smallest_singular_value(J) < 1e-12 * np.linalg.norm(J)
    # Graded scales: relative accuracy where the Gram matrix would lose it.
    J = np.diag([1.0, 1e-6, 1e-9])
    assert smallest_singular_value(J) == pytest.approx(1e-9, rel=1e-12)


def test_aba_on_a_branched_tree_with_every_joint_kind() -> None:
    """A Y-shaped tree built with Pinocchio's own model API: two branches from one trunk, with
    revolute and prismatic joints about the principal and unaligned axes, random placements and
    inertias (the example arms are all chains)."""
    rng = np.random.default_rng(3)

    def placement() -> pin.SE3:
        return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)

    def inertia() -> pin.Inertia:
        A = rng.normal(size=(3, 3))
        return pin.Inertia(rng.uniform(0.5, 3.0), rng.normal(size=3) * 0.1, A @ A.T + np.eye(3))

    kinds = [
        pin.JointModelRZ(), pin.JointModelPX(), pin.JointModelRY(),
        pin.JointModelRevoluteUnaligned(*(rng.normal(size=3) / np.sqrt(3))),
        pin.JointModelPrismaticUnaligned(*(rng.normal(size=3) / np.sqrt(3))), pin.JointModelRX(),
    ]  # fmt: skip
    parents = [0, 1, 2, 2, 1, 5]  # j1 -> j2 -> {j3, j4}; j1 -> j5 -> j6
    model = pin.Model()
    for jid, (kind, parent) in enumerate(zip(kinds, parents, strict=True), start=1):
        if isinstance(kind, pin.JointModelRevoluteUnaligned | pin.JointModelPrismaticUnaligned):
            kind.axis = kind.axis / np.linalg.norm(kind.axis)
        model.addJoint(parent, kind, placement(), f"j{jid}")
        model.appendBodyToJoint(jid, inertia(), pin.SE3.Identity())
    assert len(set(model.parents[1:])) < model.njoints - 1  # a joint with two children
    model.armature = rng.uniform(0.0, 1.0, model.nv)
    data = model.createData()
    tree = KinematicTree.from_pinocchio(model).kernel()
    for _ in range(20):
        q, qd, tau = rng.normal(size=(3, model.nv))
        expected = pin.aba(model, data, q, qd, tau)
        np.testing.assert_allclose(aba(q, qd, tau, tree), expected, rtol=1e-10, atol=1e-10)


def test_a_kernel_for_compiled_callers_only_refuses_a_call_from_python() -> None:
    # compiled without numba's wrapper for Python (voltarm.kernels.jit.inner): called from
    # Python anyway, numba would jump into the wrapper that is not there
    from voltarm.kernels.spatial import placement_into
    from voltarm.kernels.task import solve

    for kernel in (placement_into, solve):
        with pytest.raises(TypeError, match="is called from compiled code only"):
            kernel(np.eye(2), np.ones((2, 1)))
