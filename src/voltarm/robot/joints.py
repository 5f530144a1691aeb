"""The one classifier of Pinocchio joints: what each joint is, for every part of voltarm.

The robot's joint table (:attr:`voltarm.Robot.joints`), the compiled kernels' model
(:class:`voltarm.kernels.tree.KinematicTree`) and the bench's MuJoCo model all ask
:func:`classify_joint`, so a joint is the same kind everywhere; :func:`bounded_revolute` is the
one conversion of a URDF ``continuous`` joint. Nothing else reads Pinocchio's joint names.

The joint-level steps of building a robot live here too: Pinocchio's model of a URDF with its
parser's output caught (:func:`build_model`), the continuous joints made revolute
(:func:`continuous_as_revolute`), the locks of every joint but an arm's (:func:`lock_all_but`)
and the joints that move no mass (:func:`massless_joints`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from voltarm.errors import JointNotFoundError, MalformedURDFError, RobotModelError
from voltarm.robot.urdf_description import URDFDescription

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


def continuous_as_revolute(model: pin.Model) -> pin.Model:
    """The model with every continuous joint turned into a revolute joint without limits.

    Pinocchio parses a URDF ``continuous`` joint into an unbounded revolute joint whose
    configuration is ``(cos q, sin q)`` (nq = 2, nv = 1). voltarm's state keeps one coordinate per
    joint, so this rebuilds the model with the bounded revolute joint of the same axis
    (``RX``/``RY``/``RZ``/``RevoluteUnaligned``) and position limits ``(-inf, inf)``, keeping
    everything else: joint ids, names, parents and placements, body inertias, frames (same order,
    same parents, so geometry built from the URDF still attaches), effort, velocity, friction and
    damping. The dynamics are identical at the same angle; the angle may wind past +-pi.

    Args:
        model: A Pinocchio model (not modified).

    Returns:
        A new model; a plain copy if it has no continuous joint.
    """
    replacements = {jid: bounded_revolute(model.joints[jid]) for jid in range(1, model.njoints)}
    if all(r is None for r in replacements.values()):
        return pin.Model(model)
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity.copy()
    for jid in range(1, model.njoints):
        joint = replacements[jid] or model.joints[jid]
        new_id = new.addJoint(
            model.parents[jid], joint, model.jointPlacements[jid], model.names[jid]
        )
        if new_id != jid:  # pragma: no cover - Pinocchio numbers joints in the order added
            raise RobotModelError(f"rebuilding the model renumbered joint {model.names[jid]!r}")
        new.appendBodyToJoint(new_id, model.inertias[jid], pin.SE3.Identity())
    for frame in list(model.frames)[1:]:  # frame 0 is the universe, already in the new model
        new.addFrame(pin.Frame(frame), False)  # the inertias are already in the bodies
    # per-velocity vectors: nv and the joints' velocity indices are unchanged
    for name in (
        "effortLimit", "lowerEffortLimit", "upperEffortLimit", "velocityLimit",
        "lowerVelocityLimit", "upperVelocityLimit", "friction", "lowerDryFrictionLimit",
        "upperDryFrictionLimit", "damping", "armature", "rotorInertia", "rotorGearRatio",
    ):  # fmt: skip
        if hasattr(model, name):
            setattr(new, name, np.array(getattr(model, name), dtype=float))
    # per-position vectors: one angle where the old joint had (cos, sin)
    unbounded = {"lowerPositionLimit": -np.inf, "upperPositionLimit": np.inf}
    for name in ("lowerPositionLimit", "upperPositionLimit", "positionLimitMargin"):
        if not hasattr(model, name):
            continue
        before = np.asarray(getattr(model, name), dtype=float)
        after = np.zeros(new.nq)
        for jid in range(1, model.njoints):
            old, cur = model.joints[jid], new.joints[jid]
            if replacements[jid] is None:
                after[cur.idx_q : cur.idx_q + cur.nq] = before[old.idx_q : old.idx_q + old.nq]
            else:
                after[cur.idx_q] = unbounded.get(name, 0.0)
        setattr(new, name, after)
    return new


def lock_all_but(path: str | Path, active: Sequence[str]) -> dict[str, float]:
    """Locks for every movable joint of a URDF except ``active``: at 0, or its nearest limit.

    Args:
        path: The URDF file.
        active: The joints to keep (an arm of a robot with several).

    Returns:
        Joint name -> locked value [rad or m].

    Raises:
        JointNotFoundError: If an active joint is not in the URDF.
    """
    model = continuous_as_revolute(build_model(Path(path)))
    names = list(model.names)[1:]
    for name in active:
        if name not in names:
            raise JointNotFoundError(name, names, purpose="keep active")
    locks = {}
    for jid in range(1, model.njoints):
        if model.names[jid] in active:
            continue
        i = model.joints[jid].idx_q
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        locks[model.names[jid]] = float(np.clip(0.0, lo, hi))
    return locks


def build_model(path: Path) -> pin.Model:
    """Pinocchio's model of a URDF, with what its parser (urdfdom) prints caught.

    Raises:
        MalformedURDFError: If Pinocchio cannot build it (with urdfdom's reason).
    """
    from voltarm.capture import library_output, one_line

    try:
        with library_output() as said:
            return pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as exc:
        reason = said.reason()
        raise MalformedURDFError(
            str(path), f"Pinocchio cannot build it: {reason or one_line(str(exc))}"
        ) from exc


def massless_joints(model: pin.Model, desc: URDFDescription | None) -> dict[str, str]:
    """Active joints whose whole moving subtree has no mass and no inertia, name -> why.

    Such a joint has no inertia of its own (a zero row and column of D). Massless links on fixed
    joints (``tool0``, flanges) are merged into their parent body and harmless; so is a massless
    link whose children carry mass.
    """
    child_of = {j.name: j.child for j in desc.robot.joints} if desc is not None else {}
    without = {lk.name for lk in desc.robot.links if lk.inertial is None} if desc else None
    out = {}
    for jid in range(1, model.njoints):
        subtree = set(model.subtrees[jid])
        if any(model.inertias[k].mass > 0.0 or np.any(model.inertias[k].inertia != 0.0)
               for k in subtree):  # fmt: skip
            continue
        name = model.names[jid]
        moved = [
            f.name
            for f in model.frames
            if f.type == pin.FrameType.BODY
            and f.parentJoint in subtree
            and (without is None or f.name in without)
        ]
        link = child_of.get(name, moved[0] if moved else "?")
        out[name] = (
            f"joint {name!r} moves only massless links ({', '.join(repr(n) for n in moved)} "
            f"have no <inertial>): its motor would drive no inertia of the arm; add an "
            f"<inertial> to link {link!r}, or lock the joint (locked_joints: {{{name}: value}}) "
            "or make it fixed in the URDF"
        )
    return out
