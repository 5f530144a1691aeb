"""The kernels' rigid-body model, read once from a ``pinocchio.Model``.

:class:`Tree` is what every kernel takes (joint types, axes, placements, spatial inertias,
armature, gravity, index i = joint i + 1 of Pinocchio); :class:`KinematicTree` reads it from
Pinocchio and refuses a joint the kernels do not cover (naming it), which is how the plant's
backend is chosen (:func:`voltarm.plants.choose_backend`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from voltarm.errors import BackendError
from voltarm.robot.joints import classify_joint

REVOLUTE = 0
PRISMATIC = 1


class Tree(NamedTuple):
    """The kernels' view of a rigid-body model (index i = joint i + 1 of Pinocchio).

    Attributes:
        parent: Parent index (-1 for the root), (n,) int.
        jtype: ``REVOLUTE`` or ``PRISMATIC``, (n,) int.
        axis: Unit joint axis in the joint frame, (n, 3).
        rot: Rotation of the joint frame in its parent at q = 0, (n, 3, 3).
        pos: Position of the joint frame in its parent, (n, 3) [m].
        inertia6: Spatial inertia of each body at its joint frame, (n, 6, 6).
        armature: Added diagonal inertia (reflected rotor inertia), (n,) [kg m^2 or kg].
        gravity: Gravity in the world frame, (3,) [m/s^2].
    """

    parent: np.ndarray
    jtype: np.ndarray
    axis: np.ndarray
    rot: np.ndarray
    pos: np.ndarray
    inertia6: np.ndarray
    armature: np.ndarray
    gravity: np.ndarray


@dataclass(frozen=True)
class KinematicTree:
    """A Pinocchio model in flat arrays for the kernels (index i = joint i + 1 of Pinocchio).

    Attributes:
        parent: Parent index (-1 for the root), (n,).
        jtype: ``REVOLUTE`` or ``PRISMATIC``, (n,).
        axis: Joint axis in the joint frame, (n, 3).
        rot: Rotation of the joint frame in its parent at q = 0, (n, 3, 3).
        pos: Position of the joint frame in its parent, (n, 3).
        mass: Body masses, (n,).
        com: Body centers of mass in the joint frame, (n, 3).
        inertia: Rotational inertia about the COM in the joint frame, (n, 3, 3).
        gravity: Gravity vector in the world [m/s^2], (3,).
        armature: Pinocchio's ``model.armature``, (n,).
    """

    parent: np.ndarray
    jtype: np.ndarray
    axis: np.ndarray
    rot: np.ndarray
    pos: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    armature: np.ndarray

    @classmethod
    def from_pinocchio(cls, model: pin.Model) -> KinematicTree:
        """Read a model whose joints are all 1-DOF revolute or prismatic.

        Raises:
            BackendError: On any other joint type, naming the joint (the plant's backend choice
                falls back to Pinocchio, or refuses with ``backend="compiled"``).
        """
        n = model.njoints - 1
        parent = np.empty(n, dtype=np.int64)
        jtype = np.empty(n, dtype=np.int64)
        axis = np.zeros((n, 3))
        rot = np.zeros((n, 3, 3))
        pos = np.zeros((n, 3))
        mass = np.zeros(n)
        com = np.zeros((n, 3))
        inertia = np.zeros((n, 3, 3))
        for i in range(n):
            jid = i + 1
            joint = model.joints[jid]
            jc = classify_joint(joint)
            if joint.idx_q != i or joint.idx_v != i or (jc.axis is not None and not jc.is_axial):
                raise BackendError(
                    f"joint {model.names[jid]!r} ({jc.short_name}, nq={jc.nq}, nv={jc.nv}): "
                    "the compiled kernels need 1-DOF joints in model order",
                    joint=str(model.names[jid]),
                )
            if jc.axis is None:
                raise BackendError(
                    f"joint {model.names[jid]!r} is a {jc.short_name}: not supported by the "
                    "compiled kernels (they cover revolute and prismatic joints, aligned or not)",
                    joint=str(model.names[jid]),
                )
            jtype[i] = REVOLUTE if jc.kind == "revolute" else PRISMATIC
            axis[i] = jc.axis
            parent[i] = model.parents[jid] - 1
            placement = model.jointPlacements[jid]
            rot[i] = placement.rotation
            pos[i] = placement.translation
            body = model.inertias[jid]
            mass[i] = body.mass
            com[i] = body.lever
            inertia[i] = body.inertia
        gravity = np.array(model.gravity.linear)
        armature = np.array(model.armature, dtype=float)
        return cls(parent, jtype, axis, rot, pos, mass, com, inertia, gravity, armature)

    def kernel(self) -> Tree:
        """The arrays the kernels take."""
        return Tree(
            self.parent, self.jtype, self.axis, self.rot, self.pos, spatial_inertias(self),
            self.armature, self.gravity,
        )  # fmt: skip


def spatial_inertias(tree: KinematicTree) -> np.ndarray:
    """The constant 6 x 6 spatial inertia of every body at its joint frame, (n, 6, 6)."""
    n = tree.mass.shape[0]
    out = np.zeros((n, 6, 6))
    for i in range(n):
        m, c = tree.mass[i], tree.com[i]
        C = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
        out[i, :3, :3] = tree.inertia[i] - m * C @ C
        out[i, :3, 3:] = m * C
        out[i, 3:, :3] = -m * C
        out[i, 3:, 3:] = m * np.eye(3)
    return out
