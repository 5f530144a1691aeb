"""The one classifier of Pinocchio joints: what each joint is, for every part of voltarm.

The robot's joint table (:attr:`voltarm.Robot.joints`), the compiled kernels' model
(:class:`voltarm.kernels.rigid_body.KinematicTree`) and the bench's MuJoCo model all ask
:func:`classify_joint`, so a joint is the same kind everywhere; :func:`bounded_revolute` is the
one conversion of a URDF ``continuous`` joint. Nothing else reads Pinocchio's joint names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}

#: Pinocchio's unbounded revolute joints (URDF ``continuous``, q = (cos, sin), nq = 2, nv = 1)
#: and the bounded revolute joint of the same axis that replaces each one (q = the angle).
_UNBOUNDED_TO_BOUNDED = {
    "JointModelRUBX": pin.JointModelRX,
    "JointModelRUBY": pin.JointModelRY,
    "JointModelRUBZ": pin.JointModelRZ,
}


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


def bounded_revolute(joint: pin.JointModel) -> pin.JointModel | None:
    """The bounded revolute joint (q = the angle) that replaces an unbounded one (q = (cos, sin))
    of the same axis, or None for any other joint."""
    short = joint.shortname()
    if short in _UNBOUNDED_TO_BOUNDED:
        return _UNBOUNDED_TO_BOUNDED[short]()
    if short == "JointModelRevoluteUnboundedUnaligned":
        return pin.JointModelRevoluteUnaligned(np.array(joint.extract().axis, dtype=float))
    return None
