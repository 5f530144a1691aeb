"""The rigid-body arm: a URDF turned into a Pinocchio model, its dynamics terms and task kinematics.

Notation follows the paper (eq. 1): ``D(q) qdd + C(q, qd) qd + G(q) = tau``. The task point is the
origin of a chosen frame (``end_effector``); its Jacobian is the linear part of the frame Jacobian
expressed in the world-aligned frame at that point (eq. 9), and ``Jdot qd`` its bias acceleration
(eq. 10).
"""

from __future__ import annotations

import contextlib
import logging
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from voltarm.errors import (
    FrameNotFoundError,
    JointNotFoundError,
    MalformedURDFError,
    RobotModelError,
    StateError,
    UnsupportedJointError,
    URDFNotFoundError,
)
from voltarm.robot.joints import bounded_revolute, classify_joint
from voltarm.robot.kinematics import FrameKinematics
from voltarm.robot.sources import example_robot_data_share, example_robot_urdf

if TYPE_CHECKING:
    import yourdfpy  # imported when a URDF is parsed: it imports trimesh (0.5 s)

FloatArray = np.ndarray


@dataclass(frozen=True)
class JointInfo:
    """One active (motor-driven) joint.

    Attributes:
        name: URDF joint name.
        kind: ``"revolute"``, ``"prismatic"`` or ``"continuous"`` (a revolute joint without
            position limits: ``lower = -inf``, ``upper = inf``); for another 1-DOF joint of a
            model built by hand, Pinocchio's name of it (e.g. ``"helicalunaligned"``).
        lower: Lower position limit [rad or m].
        upper: Upper position limit [rad or m].
        effort: Effort limit [N m or N].
        velocity: Velocity limit [rad/s or m/s].
    """

    name: str
    kind: str
    lower: float
    upper: float
    effort: float
    velocity: float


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
    model = continuous_as_revolute(pin.buildModelFromUrdf(str(path)))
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


def _resolve_package_path(filename: str, package_dirs: Sequence[Path], urdf_dir: Path) -> str:
    """Resolve ``package://pkg/rest`` (or a relative path) against the package directories."""
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        for base in package_dirs:
            candidate = Path(base) / rest
            if candidate.exists():
                return str(candidate)
        return filename
    if filename.startswith("file://"):
        return filename[len("file://") :]
    path = Path(filename)
    return str(path if path.is_absolute() else urdf_dir / path)


@dataclass(frozen=True)
class URDFMimic:
    """A joint's ``<mimic>``: leader joint, multiplier, offset (None where the URDF omits it)."""

    joint: str
    multiplier: float | None
    offset: float | None


@dataclass(frozen=True)
class URDFJoint:
    """What voltarm reads of a URDF ``<joint>`` beyond Pinocchio's model."""

    name: str
    type: str
    child: str
    mimic: URDFMimic | None


@dataclass(frozen=True)
class URDFLink:
    """A URDF ``<link>``: its name and whether it has an ``<inertial>`` (None if not)."""

    name: str
    inertial: bool | None


@dataclass(frozen=True)
class URDFSummary:
    """The ``<robot>`` of a validated URDF: its joints and links."""

    joints: tuple[URDFJoint, ...]
    links: tuple[URDFLink, ...]


@dataclass(frozen=True)
class URDFDescription:
    """What voltarm keeps of a URDF validated by yourdfpy (``.robot.joints``, ``.robot.links``).

    yourdfpy imports trimesh (half a second), so a validated description is cached by the
    file's content (:func:`_check_urdf`): a run of an unchanged URDF does not import either.
    """

    robot: URDFSummary

    @classmethod
    def from_yourdfpy(cls, desc: yourdfpy.URDF) -> URDFDescription:
        def mimic(j: object) -> URDFMimic | None:
            m = getattr(j, "mimic", None)
            return None if m is None else URDFMimic(m.joint, m.multiplier, m.offset)

        joints = tuple(URDFJoint(j.name, j.type, j.child, mimic(j)) for j in desc.robot.joints)
        links = tuple(
            URDFLink(lk.name, None if lk.inertial is None else True) for lk in desc.robot.links
        )
        return cls(URDFSummary(joints, links))

    def to_json(self) -> str:
        import json
        from dataclasses import asdict

        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> URDFDescription:
        import json

        raw = json.loads(text)["robot"]
        joints = tuple(
            URDFJoint(j["name"], j["type"], j["child"],
                      URDFMimic(**j["mimic"]) if j["mimic"] is not None else None)
            for j in raw["joints"]
        )  # fmt: skip
        links = tuple(URDFLink(lk["name"], lk["inertial"]) for lk in raw["links"])
        return cls(URDFSummary(joints, links))


def _description_cache(data: bytes) -> Path | None:
    """Where the validated description of a URDF with these bytes is cached (None: nowhere)."""
    import hashlib
    import os

    try:
        from platformdirs import user_cache_dir
    except ImportError:  # pragma: no cover - a dependency
        return None
    folder = os.environ.get("VOLTARM_URDF_CACHE") or os.path.join(
        user_cache_dir("voltarm", appauthor=False), "urdf"
    )
    return Path(folder) / (hashlib.sha256(data).hexdigest()[:32] + ".json")


def _check_urdf(path: Path, package_dirs: Sequence[Path]) -> URDFDescription:
    """Parse and validate a URDF with yourdfpy; return what voltarm needs of the description.

    The validation depends on the file's content only (meshes are not loaded), so its result is
    cached by content in the user cache folder; a URDF seen before skips yourdfpy.

    Raises:
        MalformedURDFError: If the XML does not parse or the description is incomplete.
    """
    try:
        data = path.read_bytes()
        ET.fromstring(data)
    except ET.ParseError as exc:
        raise MalformedURDFError(str(path), f"XML does not parse: {exc}") from exc
    cached = _description_cache(data)
    if cached is not None and cached.is_file():
        with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
            return URDFDescription.from_json(cached.read_text())
    urdf_dir = path.parent

    def handler(fname: str) -> str:
        return _resolve_package_path(fname, package_dirs, urdf_dir)

    import yourdfpy

    yd_logger = logging.getLogger("yourdfpy")
    previous = yd_logger.level
    yd_logger.setLevel(logging.ERROR)
    try:
        desc = yourdfpy.URDF.load(
            str(path), build_scene_graph=False, load_meshes=False, filename_handler=handler
        )
    except Exception as exc:  # yourdfpy raises assorted types on bad input
        raise MalformedURDFError(str(path), f"{type(exc).__name__}: {exc}") from exc
    finally:
        yd_logger.setLevel(previous)
    if not desc.validate():
        reasons = "; ".join(str(e) for e in desc.errors)
        raise MalformedURDFError(str(path), reasons or "yourdfpy validation failed")
    if desc.robot is None or not desc.robot.links:
        raise MalformedURDFError(str(path), "no <link> in the description")
    _check_inertials(path, desc)
    out = URDFDescription.from_yourdfpy(desc)
    if cached is not None:
        import os
        import tempfile

        with contextlib.suppress(OSError):  # a read-only cache folder: validate every time
            cached.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=cached.parent, suffix=".tmp")
            with os.fdopen(fd, "w") as fh:
                fh.write(out.to_json())
            os.replace(tmp, cached)
    return out


def _check_inertials(path: Path, desc: yourdfpy.URDF) -> None:
    """Refuse a physically impossible ``<inertial>``: a negative or non-finite mass, or an
    inertia matrix that is not symmetric positive semi-definite (a zero inertia, a point mass,
    is accepted, and so is rounding noise: an eigenvalue above -1e-6 kg m^2 or -1e-3 of the
    largest).

    Raises:
        MalformedURDFError: Naming the link.
    """
    for link in desc.robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        mass = float(inertial.mass) if inertial.mass is not None else 0.0
        if not np.isfinite(mass) or mass < 0:
            raise MalformedURDFError(
                str(path), f"link {link.name!r} has mass {mass:g} kg: a mass must be >= 0"
            )
        inertia = np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)),
                             dtype=float)  # fmt: skip
        if not np.all(np.isfinite(inertia)):
            raise MalformedURDFError(str(path), f"link {link.name!r} has a non-finite inertia")
        eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
        # tolerance: published URDFs carry rounding noise of ~1e-8 kg m^2 in tiny inertias
        if eig[0] < -max(1e-6, 1e-3 * float(np.max(np.abs(eig)))):
            raise MalformedURDFError(
                str(path),
                f"link {link.name!r} has an inertia matrix that is not positive semi-definite "
                f"(eigenvalues {', '.join(f'{e:.3g}' for e in eig)} kg m^2): every principal "
                "moment must be >= 0",
            )


def _refuse_active_mimics(desc: URDFDescription, locked: Mapping[str, float]) -> None:
    """Refuse a ``<mimic>`` joint that is not locked: its own motor would drive it freely.

    Raises:
        UnsupportedJointError: Naming the joint, its leader, and the fix.
    """
    for joint in desc.robot.joints:
        mimic = getattr(joint, "mimic", None)
        if mimic is None or joint.type == "fixed" or joint.name in locked:
            continue  # a fixed joint with a <mimic> tag (Talos' fingers) does not move
        raise UnsupportedJointError(
            f"joint {joint.name!r} mimics joint {mimic.joint!r} (multiplier "
            f"{mimic.multiplier if mimic.multiplier is not None else 1.0:g}, offset "
            f"{mimic.offset if mimic.offset is not None else 0.0:g}); voltarm drives every active "
            f"joint with its own motor and does not model the coupling: lock it "
            f"(locked_joints: {{{joint.name}: value}}) or remove the <mimic>"
        )


def _massless_joints(model: pin.Model, desc: URDFDescription | None) -> dict[str, str]:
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


def _frame_id(model: pin.Model, name: str) -> int:
    """Id of the frame ``name``; the link's (body) frame where a joint has the same name."""
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if len(ids) > 1:
        bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
        ids = bodies or ids
    return ids[0]


class Robot:
    """An arm whose active joints are all revolute, continuous or prismatic, with one task frame.

    Build it with :meth:`from_urdf` or :meth:`from_example_robot_data`. All arrays returned are new
    arrays (never views into Pinocchio's data).

    Every joint has one position coordinate (``nq == nv``). A URDF ``continuous`` joint is a
    revolute joint without position limits (``lower = -inf``, ``upper = inf``,
    :func:`continuous_as_revolute`): q holds its angle [rad], which may wind past +-pi, not
    Pinocchio's ``(cos, sin)`` pair. A joint that mimics another is refused unless locked; a joint
    that moves only massless links is refused by the plant (:meth:`check_inertia`).

    Attributes:
        model: The (reduced) Pinocchio model. Treat as read-only.
        end_effector: Name of the task frame.
        urdf_path: The URDF it came from.
        package_dirs: Folders used to resolve ``package://`` paths.
        locked_joints: Joints removed from the model, name -> locked value.
    """

    def __init__(
        self,
        model: pin.Model,
        end_effector: str,
        *,
        urdf_path: Path,
        package_dirs: Sequence[Path] = (),
        locked_joints: Mapping[str, float] | None = None,
        full_model: pin.Model | None = None,
        reference_configuration: FloatArray | None = None,
        description: URDFDescription | None = None,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.urdf_path = Path(urdf_path)
        self.package_dirs = tuple(Path(p) for p in package_dirs)
        self.locked_joints = dict(locked_joints or {})
        self.full_model = full_model if full_model is not None else model
        self.reference_configuration = (
            np.asarray(reference_configuration, dtype=float).copy()
            if reference_configuration is not None
            else pin.neutral(self.full_model)
        )
        self.description = description
        self.joints = self._active_joints()
        self._massless = _massless_joints(model, description)
        if not model.existFrame(end_effector):
            raise FrameNotFoundError(end_effector, self.frame_names)
        self.end_effector = end_effector
        self.frame_id = _frame_id(model, end_effector)
        self.locked_joint_ids: tuple[int, ...] = ()
        #: The task frame's kinematics, with their own ``pinocchio.Data``.
        self.kinematics = FrameKinematics(model, self.frame_id)
        self._geometry: dict[str, pin.GeometryModel] = {}

    # --- construction -----------------------------------------------------------------------

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        end_effector: str,
        locked_joints: Mapping[str, float] | None = None,
        package_dirs: Sequence[str | Path] | None = None,
    ) -> Robot:
        """Load an arm from a URDF file.

        Args:
            path: The URDF file.
            end_effector: Name of the task frame (a link or any frame of the model).
            locked_joints: Joints to remove from the model, name -> locked value [rad or m].
            package_dirs: Folders that contain the packages named by ``package://`` mesh paths.
                The URDF's folder and example-robot-data's share folder are always searched.

        Returns:
            The robot.

        Raises:
            URDFNotFoundError: If the file does not exist.
            MalformedURDFError: If it is not a valid URDF.
            JointNotFoundError: If a locked joint is not in the model.
            FrameNotFoundError: If the task frame is not in the model (lists the valid ones).
            UnsupportedJointError: If an active joint is not a 1-DOF revolute, continuous or
                prismatic joint, or mimics another joint. (A joint that moves only massless
                links loads, for kinematics; :meth:`check_inertia` refuses it for dynamics.)
        """
        path = Path(path).expanduser()
        if not path.is_file():
            hint = "no such file" if not path.exists() else "not a file"
            raise URDFNotFoundError(str(path), hint)
        dirs = [Path(p) for p in (package_dirs or [])] + [path.parent]
        with contextlib.suppress(URDFNotFoundError):
            dirs.append(example_robot_data_share())
        desc = _check_urdf(path, dirs)
        try:
            full = pin.buildModelFromUrdf(str(path))
        except (ValueError, RuntimeError) as exc:
            raise MalformedURDFError(str(path), f"Pinocchio cannot build it: {exc}") from exc
        full = continuous_as_revolute(full)
        locked = dict(locked_joints or {})
        _refuse_active_mimics(desc, locked)
        q_ref = pin.neutral(full)
        lock_ids = []
        valid = [n for n in list(full.names)[1:]]
        for name, value in locked.items():
            if not full.existJointName(name):
                raise JointNotFoundError(name, valid)
            jid = full.getJointId(name)
            joint = full.joints[jid]
            if joint.nq != 1:
                raise UnsupportedJointError(
                    f"cannot lock joint {name!r} at a scalar value: it has {joint.nq} coordinates; "
                    'make it type="fixed" in the URDF instead'
                )
            lower = full.lowerPositionLimit[joint.idx_q]
            upper = full.upperPositionLimit[joint.idx_q]
            if not lower - 1e-12 <= float(value) <= upper + 1e-12:
                raise RobotModelError(
                    f"cannot lock joint {name!r} at {value}: outside its limits [{lower}, {upper}]"
                )
            q_ref[joint.idx_q] = float(value)
            lock_ids.append(jid)
        try:
            model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else pin.Model(full)
        except ValueError as exc:  # e.g. a locked joint and a link with the same name
            raise RobotModelError(
                f"Pinocchio cannot lock {', '.join(locked)} in {str(path)!r}: {exc}; "
                "a joint whose name is also a link's name cannot be locked, leave it active"
            ) from exc
        robot = cls(
            model,
            end_effector,
            urdf_path=path,
            package_dirs=dirs,
            locked_joints=locked,
            full_model=full,
            reference_configuration=q_ref,
            description=desc,
        )
        robot.locked_joint_ids = tuple(lock_ids)
        return robot

    @classmethod
    def from_example_robot_data(
        cls,
        name: str,
        end_effector: str | None = None,
        locked_joints: Mapping[str, float] | None = None,
    ) -> Robot:
        """Load a known arm of ``example-robot-data`` (see :data:`voltarm.robot.sources.ARMS`).

        Args:
            name: The arm's name, e.g. ``"ur5"``, ``"kinova"`` or ``"pr2_left"``.
            end_effector: Task frame; defaults to the arm's tool frame.
            locked_joints: Joints to lock; defaults to the arm's gripper joints. For a robot with
                more than one arm (``ArmEntry.arm``), every joint outside the arm stays locked
                (at 0 or its nearest limit); these locks add to or change those.

        Returns:
            The robot.
        """
        path, entry = example_robot_urdf(name)
        locks = dict(entry.locked_joints if locked_joints is None else locked_joints)
        if entry.arm:
            locks = {**lock_all_but(path, entry.arm), **locks}
        return cls.from_urdf(
            path,
            end_effector or entry.end_effector,
            locks,
            package_dirs=[example_robot_data_share()],
        )

    def _active_joints(self) -> tuple[JointInfo, ...]:
        m = self.model
        infos = []
        for jid in range(1, m.njoints):
            joint = m.joints[jid]
            jc = classify_joint(joint)
            short = jc.short_name
            if joint.nq != 1 or joint.nv != 1:
                what = {"JointModelFreeFlyer": "a floating base"}.get(short, f"a {short}")
                raise UnsupportedJointError(
                    f"joint {m.names[jid]!r} is {what} with nq={joint.nq}, nv={joint.nv}: one "
                    "motor cannot drive it and one value cannot lock it; voltarm drives fixed-base "
                    'arms of revolute, continuous and prismatic joints: make it type="fixed" in '
                    "the URDF, or replace it by a chain of 1-DOF joints"
                )
            i = joint.idx_q
            kind = jc.kind
            if (
                kind == "revolute"
                and np.isinf(m.lowerPositionLimit[i])
                and np.isinf(m.upperPositionLimit[i])
            ):
                kind = "continuous"
            infos.append(
                JointInfo(
                    name=m.names[jid],
                    kind=kind,
                    lower=float(m.lowerPositionLimit[i]),
                    upper=float(m.upperPositionLimit[i]),
                    effort=float(m.effortLimit[i]),
                    velocity=float(m.velocityLimit[i]),
                )
            )
        return tuple(infos)

    def check_inertia(self) -> None:
        """Refuse an active joint without inertia: one that moves only massless links.

        Kinematics need no mass, so such a robot loads (the SCARA's wrist, ``joint4``, is such a
        joint); its dynamics are undefined, so the plant (:class:`voltarm.plants.ElectricArm`)
        calls this first.

        Raises:
            UnsupportedJointError: Naming the joint, its massless links and the fixes.
        """
        if self._massless:
            raise UnsupportedJointError(next(iter(self._massless.values())))

    # --- description ------------------------------------------------------------------------

    @property
    def name(self) -> str:
        """The model's name (the URDF robot name)."""
        return str(self.model.name)

    @property
    def nq(self) -> int:
        """Number of position coordinates of the active joints."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of velocity coordinates (= number of motors)."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """Names of the active joints, in the order of q."""
        return [j.name for j in self.joints]

    @property
    def frame_names(self) -> list[str]:
        """Names of all frames of the model."""
        return [f.name for f in self.model.frames]

    @property
    def lower_limits(self) -> FloatArray:
        """Lower position limits [rad or m]."""
        return np.array([j.lower for j in self.joints])

    @property
    def upper_limits(self) -> FloatArray:
        """Upper position limits [rad or m]."""
        return np.array([j.upper for j in self.joints])

    def neutral(self) -> FloatArray:
        """The neutral configuration, moved inside the joint limits."""
        return np.clip(pin.neutral(self.model), self.lower_limits, self.upper_limits)

    def _check(self, name: str, value: FloatArray, size: int) -> FloatArray:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (size,):
            raise StateError(f"{name} must have shape ({size},), got {arr.shape}")
        return arr

    def geometry(self, kind: str = "visual") -> pin.GeometryModel:
        """The URDF's visual (or collision) geometry, attached to this (reduced) model.

        ``package://`` mesh paths are resolved against :attr:`package_dirs`. The placements of
        geometries behind a locked joint include its locked value.

        Args:
            kind: ``"visual"`` or ``"collision"``.
        """
        if kind not in self._geometry:
            gtype = pin.GeometryType.VISUAL if kind == "visual" else pin.GeometryType.COLLISION
            dirs = [str(p) for p in self.package_dirs]
            try:
                full_geom = pin.buildGeomFromUrdf(
                    self.full_model, str(self.urdf_path), gtype, package_dirs=dirs
                )
            except (ValueError, RuntimeError) as exc:  # e.g. "Mesh x.stl could not be found."
                raise MalformedURDFError(
                    str(self.urdf_path), f"its {kind} geometry cannot be loaded: {exc}"
                ) from exc
            if self.locked_joint_ids:
                _, geom = pin.buildReducedModel(
                    self.full_model, full_geom, list(self.locked_joint_ids),
                    self.reference_configuration,
                )  # fmt: skip
            else:
                geom = full_geom
            self._geometry[kind] = geom
        return self._geometry[kind]

    def check_geometry(self, kind: str = "visual") -> None:
        """Load the visual (or collision) geometry now and check that every mesh file it names
        exists and can be read, so that a run's playback cannot fail on it after the run.

        Raises:
            MalformedURDFError: Naming the mesh that is missing or unreadable.
        """
        for obj in self.geometry(kind).geometryObjects:
            mesh = str(getattr(obj, "meshPath", "") or "")
            if not mesh or mesh.startswith(("BOX", "SPHERE", "CYLINDER", "CAPSULE")):
                continue
            path = Path(mesh)
            if path.suffix and not (path.is_file() and os.access(path, os.R_OK)):
                raise MalformedURDFError(
                    str(self.urdf_path), f"mesh {mesh!r} of {obj.name!r} is missing or unreadable"
                )

    # --- dynamics (eq. 1) -------------------------------------------------------------------

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """Joint-space inertia matrix D(q) [kg m^2, kg], symmetric, n x n (no rotor inertia)."""
        q = self._check("q", q, self.nq)
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def coriolis(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """Centrifugal and Coriolis torques C(q, qd) qd [N m or N], n."""
        q = self._check("q", q, self.nq)
        qd = self._check("qd", qd, self.nv)
        nle = pin.nonLinearEffects(self.model, self.data, q, qd)
        g = pin.computeGeneralizedGravity(self.model, self.data, q)
        return np.array(nle - g)

    def gravity(self, q: FloatArray) -> FloatArray:
        """Gravity torques G(q) [N m or N], n."""
        q = self._check("q", q, self.nq)
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, q))

    # --- task kinematics (eqs. 9-10) --------------------------------------------------------

    def task_position(self, q: FloatArray) -> FloatArray:
        """Origin of the task frame in the world frame [m], 3."""
        q = self._check("q", q, self.nq)
        return self.kinematics.position(q)

    def task_rotation(self, q: FloatArray) -> FloatArray:
        """Orientation of the task frame in the world frame, 3 x 3."""
        q = self._check("q", q, self.nq)
        return self.kinematics.rotation(q)

    def task_jacobian(self, q: FloatArray) -> FloatArray:
        """Linear Jacobian of the task point, world-aligned [m/rad or -], 3 x n (eq. 9)."""
        q = self._check("q", q, self.nq)
        return self.kinematics.linear_jacobian(q)

    def task_bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """``Jdot(q, qd) qd`` [m/s^2], 3: the task point's acceleration when qdd = 0 (eq. 10)."""
        q = self._check("q", q, self.nq)
        qd = self._check("qd", qd, self.nv)
        return self.kinematics.bias_acceleration(q, qd)

    def joints_on_task_point(self, q: FloatArray, tol: float = 1e-9) -> list[str]:
        """The revolute joints whose axis passes through the task point at q (they cannot move
        it: a zero column of the task Jacobian, a singularity from the start)."""
        J = self.task_jacobian(q)
        scale = max(1.0, float(np.max(np.abs(J))) if J.size else 1.0)
        return [
            j.name
            for k, j in enumerate(self.joints)
            if j.kind in ("revolute", "continuous") and float(np.linalg.norm(J[:, k])) < tol * scale
        ]

    def axis_hint(self, q: FloatArray) -> str:
        """``"; ..."``: why the task point may be stuck, when a joint axis passes through it."""
        on = self.joints_on_task_point(q)
        if not on:
            return ""
        names = ", ".join(repr(n) for n in on)
        which = f"joint {names}, which cannot" if len(on) == 1 else f"joints {names}, which cannot"
        return (
            f"; the task point is the origin of frame {self.end_effector!r}, which lies on the "
            f"axis of {which} move it (singular from the start): the likely cause; choose a "
            "frame away from the axis (robot.end_effector)"
        )
