"""The one classifier of Pinocchio joints: what each joint is, for every part of voltarm.

The robot's joint table (:attr:`voltarm.Robot.joints`), the compiled kernels' model
(:class:`voltarm.kernels.rigid_body.KinematicTree`) and the bench's MuJoCo model all ask
:func:`classify_joint`, so a joint is the same kind everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class JointClass:
    """What a joint is.

    Attributes:
        kind: ``"revolute"`` or ``"prismatic"`` (a 1-DOF joint about or along a fixed axis,
            aligned with a frame axis or not), or, for any other joint, Pinocchio's short name
            without ``JointModel``, lower case (``"helicalunaligned"``, ``"freeflyer"``).
        axis: The unit axis in the joint frame for a revolute or prismatic joint, else None.
        short_name: Pinocchio's short name (``"JointModelRZ"``).
        nq, nv: Configuration and velocity sizes.
    """

    kind: str
    axis: tuple[float, float, float] | None
    short_name: str
    nq: int
    nv: int

    @property
    def is_axial(self) -> bool:
        """A 1-DOF revolute or prismatic joint with one coordinate (what one motor drives and
        the compiled kernels cover)."""
        return self.axis is not None and self.nq == 1 and self.nv == 1


def classify_joint(joint: pin.JointModel) -> JointClass:
    """Classify one Pinocchio joint model (``model.joints[jid]``)."""
    short = joint.shortname()
    kind = short.replace("JointModel", "")
    axis: tuple[float, float, float] | None = None
    if kind in ("RX", "RY", "RZ", "PX", "PY", "PZ"):
        axis = _AXES[kind[1]]
        kind = "revolute" if kind[0] == "R" else "prismatic"
    elif kind in ("RevoluteUnaligned", "PrismaticUnaligned"):
        axis = tuple(float(a) for a in np.asarray(joint.extract().axis, dtype=float))  # type: ignore[assignment]
        kind = "revolute" if kind.startswith("Revolute") else "prismatic"
    else:
        kind = kind.lower()
    return JointClass(kind, axis, short, int(joint.nq), int(joint.nv))
