"""The rigid-body arm: a URDF turned into a Pinocchio model, its dynamics terms and task kinematics.

Notation follows the paper (eq. 1): ``D(q) qdd + C(q, qd) qd + G(q) = tau``. The task point is the
origin of a chosen frame (``end_effector``); its Jacobian is the linear part of the frame Jacobian
expressed in the world-aligned frame at that point (eq. 9), and ``Jdot qd`` its bias acceleration
(eq. 10).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from voltarm.capture import library_output, one_line
from voltarm.errors import (
    FrameNotFoundError,
    JointNotFoundError,
    MalformedURDFError,
    MeshPathError,
    NoActiveJointError,
    RobotModelError,
    StateError,
    UnsupportedJointError,
    URDFNotFoundError,
)
from voltarm.robot import meshes
from voltarm.robot.joints import (
    build_model,
    classify_joint,
    continuous_as_revolute,
    lock_all_but,
    massless_joints,
)
from voltarm.robot.kinematics import FrameKinematics
from voltarm.robot.sources import example_robot_data_share, example_robot_urdf
from voltarm.robot.urdf_check import check_urdf, refuse_active_mimics
from voltarm.robot.urdf_description import URDFDescription

__all__ = ["JointInfo", "Robot", "continuous_as_revolute", "lock_all_but"]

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
        if model.nv == 0:  # Pinocchio's task kinematics crash on an empty configuration
            raise NoActiveJointError(str(self.urdf_path), list(self.locked_joints))
        self.joints = self._active_joints()
        self._massless = massless_joints(model, description)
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
        desc = check_urdf(path, dirs)
        full = continuous_as_revolute(build_model(path))
        locked = dict(locked_joints or {})
        refuse_active_mimics(desc, locked)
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
                with library_output() as said:
                    full_geom = pin.buildGeomFromUrdf(
                        self.full_model, str(self.urdf_path), gtype, package_dirs=dirs
                    )
            except (ValueError, RuntimeError) as exc:  # e.g. "Mesh x.stl could not be found."
                extra = said.reason()
                reason = one_line(str(exc)) + (
                    f" ({extra})" if extra and extra not in str(exc) else ""
                )
                raise MalformedURDFError(
                    str(self.urdf_path), f"its {kind} geometry cannot be loaded: {reason}"
                ) from exc
            self._confine_meshes(full_geom)
            if self.locked_joint_ids:
                _, geom = pin.buildReducedModel(
                    self.full_model, full_geom, list(self.locked_joint_ids),
                    self.reference_configuration,
                )  # fmt: skip
            else:
                geom = full_geom
            self._geometry[kind] = geom
        return self._geometry[kind]

    def _confine_meshes(self, geom: pin.GeometryModel) -> None:
        """Refuse a mesh file Pinocchio found outside the URDF's folder and package folders.

        Raises:
            MeshPathError: Naming the mesh.
        """
        allowed = meshes.roots(self.urdf_path.parent, self.package_dirs)
        for obj in geom.geometryObjects:
            mesh = str(getattr(obj, "meshPath", "") or "")
            if mesh and Path(mesh).suffix and not meshes.inside(Path(mesh), allowed):
                raise MeshPathError(str(self.urdf_path), mesh, os.path.realpath(mesh),
                                    [str(r) for r in allowed])  # fmt: skip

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
