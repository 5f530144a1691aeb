"""Compiled (numba) rigid-body algorithms for chains and trees of revolute and prismatic joints.

The plant's derivative and the controller's kinematics run thousands of times per simulated
second; from Python, each small numpy or Pinocchio call costs microseconds of overhead. These
kernels take the same model as Pinocchio (read once from a ``pinocchio.Model``: joint types,
axes, placements, inertias, armature) and compute, without leaving compiled code:

- :func:`aba`: the articulated-body algorithm (Featherstone), joint accelerations from torques;
- :func:`frame_kinematics`: the world pose of a frame and its world-aligned Jacobian;
- :func:`rk4_steps`, :func:`advance_period_into`: RK4 steps and one sampling period (amplifier,
  RK4, state checks) of the electrically driven arm (docs/model.md).

The model travels as named tuples of arrays (:class:`Tree`, :class:`Drive`) and the scratch
memory as a :class:`Workspace` allocated once per run, so the inner loops neither allocate nor
unpack long argument lists. The ABA keeps each joint's placement as a rotation and a translation
and transforms the articulated inertias to the parent in 3 x 3 blocks (``X^T I X`` with
``X = [[E, 0], [-E [p]x, E]]``), about a third of the flops of the 6 x 6 products.

They are checked against Pinocchio's ``aba``, ``getFrameJacobian`` and frame placements in the
tests. Spatial vectors here are ordered (angular, linear), as in Featherstone's book.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numba import njit
from numba.core.cpu import CPUTargetOptions

from voltarm.errors import BackendError
from voltarm.robot.joints import classify_joint
from voltarm.status import Status

REVOLUTE = 0
PRISMATIC = 1
#: Velocity scale of the smooth Coulomb friction ``F_c tanh(qd / eps)`` [rad/s or m/s]. The one
#: definition (compiled into the kernels; :class:`voltarm.plants.ElectricModel` re-exports it).
FRICTION_EPS = 1e-3
#: A joint is outside its limits when it passes them by more than this [rad or m]. The one
#: definition, like :data:`FRICTION_EPS`.
LIMIT_TOLERANCE = 1e-9

# The status codes the kernels return, as plain integers (numba freezes them at compile time).
_OK = int(Status.OK)
_NON_FINITE_STATE = int(Status.NON_FINITE_STATE)
_JOINT_LIMIT = int(Status.JOINT_LIMIT)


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


class Drive(NamedTuple):
    """Per-joint coefficients of the drive: motor circuit, rotor damping and joint friction, as
    the kernels take them (built by :meth:`voltarm.plants.ElectricModel.drive`; docs/model.md).

    Attributes:
        km_r: ``Km / r`` [N m/A]. b_r2: ``B / r^2`` [N m s/rad]. kb_r: ``Kb / r`` [V s/rad].
        res: ``R`` [ohm]. inv_l: ``1 / L`` [1/H]. fv: viscous friction [N m s/rad].
        fc: Coulomb friction [N m], smoothed with :data:`FRICTION_EPS`.
    """

    km_r: np.ndarray
    b_r2: np.ndarray
    kb_r: np.ndarray
    res: np.ndarray
    inv_l: np.ndarray
    fv: np.ndarray
    fc: np.ndarray


class Workspace(NamedTuple):
    """Scratch arrays of the ABA and RK4 kernels for n joints (see :func:`workspace`)."""

    R: np.ndarray  # (n, 3, 3) joint rotation in the parent
    p: np.ndarray  # (n, 3) joint origin in the parent
    v: np.ndarray  # (n + 1, 6) body velocities; row n: the base
    c: np.ndarray  # (n, 6) velocity-product accelerations
    IA: np.ndarray  # (n, 6, 6) articulated inertias
    pA: np.ndarray  # (n, 6) articulated bias forces  # noqa: N815 (Featherstone's name)
    U: np.ndarray  # (n, 6) IA S
    D: np.ndarray  # (n,) S^T IA S + armature
    u: np.ndarray  # (n,) tau - S^T pA
    a: np.ndarray  # (n + 1, 6) body accelerations; row n: the base (-gravity)
    Ia: np.ndarray  # (6, 6) articulated inertia passed to the parent
    f6: np.ndarray  # (6,) spatial scratch
    tau: np.ndarray  # (n,) joint torques
    u_in: np.ndarray  # (n,) circuit input v - phi
    stage: np.ndarray  # (3 n,) RK4 stage state
    k: np.ndarray  # (4, 3 n) RK4 slopes


@njit(cache=True)
def workspace(n: int) -> Workspace:  # pragma: no cover - compiled
    """Allocate the scratch arrays for n joints (once per run; the kernels reuse them)."""
    return Workspace(
        np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n + 1, 6)), np.zeros((n, 6)),
        np.zeros((n, 6, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.zeros(n), np.zeros(n),
        np.zeros((n + 1, 6)), np.zeros((6, 6)), np.zeros(6),
        np.zeros(n), np.zeros(n), np.zeros(3 * n), np.zeros((4, 3 * n)),
    )  # fmt: skip


def new_workspace(n: int) -> Workspace:
    """:func:`workspace` allocated from Python: the same arrays (C-contiguous float64, so the
    kernels see the same types) without compiling an allocator (0.4 s of a first run)."""
    return Workspace(
        np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n + 1, 6)), np.zeros((n, 6)),
        np.zeros((n, 6, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.zeros(n), np.zeros(n),
        np.zeros((n + 1, 6)), np.zeros((6, 6)), np.zeros(6),
        np.zeros(n), np.zeros(n), np.zeros(3 * n), np.zeros((4, 3 * n)),
    )  # fmt: skip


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


# The kernels of the inner loop allocate nothing, so they are compiled without numba's reference
# counting (``_nrt=False``): with it, every array argument and every view costs an atomic
# increment and decrement, which took about half of the ABA's time (measured with perf on the
# SCARA: 2.2 us per ABA with it, 1.1 us without). They take whole arrays and row indices, not
# views. ``_nrt`` is an option of numba's CPU target since 2015, not of its public signature;
# if a numba release drops it, the kernels are compiled with reference counting, just slower.
_NO_REFCOUNT = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}
_no_alloc = njit(cache=True, error_model="numpy", **_NO_REFCOUNT)  # type: ignore[call-overload]


@_no_alloc
def _placement_into(
    i: int, q: float, tree: Tree, R: np.ndarray, p: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``(R[i], p[i])`` = placement of joint frame i in its parent at joint position q."""
    axis, rot, pos = tree.axis, tree.rot, tree.pos
    if tree.jtype[i] == REVOLUTE:
        x, y, z = axis[i, 0], axis[i, 1], axis[i, 2]
        c, s = np.cos(q), np.sin(q)
        t = 1.0 - c
        J00, J01, J02 = c + x * x * t, x * y * t - z * s, x * z * t + y * s
        J10, J11, J12 = y * x * t + z * s, c + y * y * t, y * z * t - x * s
        J20, J21, J22 = z * x * t - y * s, z * y * t + x * s, c + z * z * t
        for a in range(3):
            r0, r1, r2 = rot[i, a, 0], rot[i, a, 1], rot[i, a, 2]
            R[i, a, 0] = r0 * J00 + r1 * J10 + r2 * J20
            R[i, a, 1] = r0 * J01 + r1 * J11 + r2 * J21
            R[i, a, 2] = r0 * J02 + r1 * J12 + r2 * J22
            p[i, a] = pos[i, a]
    else:
        for a in range(3):
            R[i, a, 0], R[i, a, 1], R[i, a, 2] = rot[i, a, 0], rot[i, a, 1], rot[i, a, 2]
            p[i, a] = pos[i, a] + q * (
                rot[i, a, 0] * axis[i, 0] + rot[i, a, 1] * axis[i, 1] + rot[i, a, 2] * axis[i, 2]
            )


@_no_alloc
def _motion_to_child(
    R: np.ndarray, p: np.ndarray, i: int, m: np.ndarray, j: int, out: np.ndarray, o: int
) -> None:  # pragma: no cover - compiled
    """``out[o] = X_i m[j]`` for a motion vector of the parent, ``X_i`` the transform to child
    i at ``(R[i], p[i])``: angular ``R^T w``, linear ``R^T (l - p x w)``."""
    w0, w1, w2 = m[j, 0], m[j, 1], m[j, 2]
    p0, p1, p2 = p[i, 0], p[i, 1], p[i, 2]
    t0 = m[j, 3] - (p1 * w2 - p2 * w1)
    t1 = m[j, 4] - (p2 * w0 - p0 * w2)
    t2 = m[j, 5] - (p0 * w1 - p1 * w0)
    for a in range(3):
        out[o, a] = R[i, 0, a] * w0 + R[i, 1, a] * w1 + R[i, 2, a] * w2
        out[o, 3 + a] = R[i, 0, a] * t0 + R[i, 1, a] * t1 + R[i, 2, a] * t2


@_no_alloc
def _force_to_parent_add(
    R: np.ndarray, p: np.ndarray, i: int, f: np.ndarray, out: np.ndarray, j: int
) -> None:  # pragma: no cover - compiled
    """``out[j] += X_i^T f`` for a force (moment, force) of child i: ``[R n + p x R f, R f]``."""
    n0 = R[i, 0, 0] * f[0] + R[i, 0, 1] * f[1] + R[i, 0, 2] * f[2]
    n1 = R[i, 1, 0] * f[0] + R[i, 1, 1] * f[1] + R[i, 1, 2] * f[2]
    n2 = R[i, 2, 0] * f[0] + R[i, 2, 1] * f[1] + R[i, 2, 2] * f[2]
    g0 = R[i, 0, 0] * f[3] + R[i, 0, 1] * f[4] + R[i, 0, 2] * f[5]
    g1 = R[i, 1, 0] * f[3] + R[i, 1, 1] * f[4] + R[i, 1, 2] * f[5]
    g2 = R[i, 2, 0] * f[3] + R[i, 2, 1] * f[4] + R[i, 2, 2] * f[5]
    p0, p1, p2 = p[i, 0], p[i, 1], p[i, 2]
    out[j, 0] += n0 + p1 * g2 - p2 * g1
    out[j, 1] += n1 + p2 * g0 - p0 * g2
    out[j, 2] += n2 + p0 * g1 - p1 * g0
    out[j, 3] += g0
    out[j, 4] += g1
    out[j, 5] += g2


@_no_alloc
def _sandwich(
    R: np.ndarray, i: int, M: np.ndarray, r0: int, c0: int
) -> tuple[float, float, float, float, float, float, float, float, float]:  # pragma: no cover
    """``R[i] M[r0:r0+3, c0:c0+3] R[i]^T``, row-major, as scalars (kept in registers)."""
    r00, r01, r02 = R[i, 0, 0], R[i, 0, 1], R[i, 0, 2]
    r10, r11, r12 = R[i, 1, 0], R[i, 1, 1], R[i, 1, 2]
    r20, r21, r22 = R[i, 2, 0], R[i, 2, 1], R[i, 2, 2]
    m00, m01, m02 = M[r0, c0], M[r0, c0 + 1], M[r0, c0 + 2]
    m10, m11, m12 = M[r0 + 1, c0], M[r0 + 1, c0 + 1], M[r0 + 1, c0 + 2]
    m20, m21, m22 = M[r0 + 2, c0], M[r0 + 2, c0 + 1], M[r0 + 2, c0 + 2]
    # T = R M
    t00 = r00 * m00 + r01 * m10 + r02 * m20
    t01 = r00 * m01 + r01 * m11 + r02 * m21
    t02 = r00 * m02 + r01 * m12 + r02 * m22
    t10 = r10 * m00 + r11 * m10 + r12 * m20
    t11 = r10 * m01 + r11 * m11 + r12 * m21
    t12 = r10 * m02 + r11 * m12 + r12 * m22
    t20 = r20 * m00 + r21 * m10 + r22 * m20
    t21 = r20 * m01 + r21 * m11 + r22 * m21
    t22 = r20 * m02 + r21 * m12 + r22 * m22
    # T R^T
    return (
        t00 * r00 + t01 * r01 + t02 * r02,
        t00 * r10 + t01 * r11 + t02 * r12,
        t00 * r20 + t01 * r21 + t02 * r22,
        t10 * r00 + t11 * r01 + t12 * r02,
        t10 * r10 + t11 * r11 + t12 * r12,
        t10 * r20 + t11 * r21 + t12 * r22,
        t20 * r00 + t21 * r01 + t22 * r02,
        t20 * r10 + t21 * r11 + t22 * r12,
        t20 * r20 + t21 * r21 + t22 * r22,
    )


@_no_alloc
def _inertia_to_parent_add(
    R: np.ndarray, p: np.ndarray, i: int, Ia: np.ndarray, out: np.ndarray, j: int
) -> None:  # pragma: no cover - compiled
    """``out[j] += X_i^T Ia X_i`` for a symmetric 6 x 6 inertia Ia of child i.

    With ``Ia = [[A, B], [B^T, C]]`` rotated to the parent's axes (``a = R A R^T`` and so on)
    and ``P = [p]x``: ``C' = c``, ``B' = b + P c``, ``A' = a + P b^T + (P b^T)^T - P c P``.
    """
    # The block offsets 0 and 3 as variables, not constants: numba compiles a kernel called with
    # a constant once per constant (as a literal type), here three times.
    three = p.shape[1]
    zero = three - three
    a00, a01, a02, _, a11, a12, _, _, a22 = _sandwich(R, i, Ia, zero, zero)  # symmetric
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = _sandwich(R, i, Ia, zero, three)
    c00, c01, c02, c10, c11, c12, c20, c21, c22 = _sandwich(R, i, Ia, three, three)
    p0, p1, p2 = p[i, 0], p[i, 1], p[i, 2]
    # P c: column k is p x c[:, k]
    q00, q10, q20 = p1 * c20 - p2 * c10, p2 * c00 - p0 * c20, p0 * c10 - p1 * c00
    q01, q11, q21 = p1 * c21 - p2 * c11, p2 * c01 - p0 * c21, p0 * c11 - p1 * c01
    q02, q12, q22 = p1 * c22 - p2 * c12, p2 * c02 - p0 * c22, p0 * c12 - p1 * c02
    # P b^T: column k is p x b[k, :]
    s00, s10, s20 = p1 * b02 - p2 * b01, p2 * b00 - p0 * b02, p0 * b01 - p1 * b00
    s01, s11, s21 = p1 * b12 - p2 * b11, p2 * b10 - p0 * b12, p0 * b11 - p1 * b10
    s02, s12, s22 = p1 * b22 - p2 * b21, p2 * b20 - p0 * b22, p0 * b21 - p1 * b20
    # (P c) P: row r is (row r of P c) x p
    w00, w01, w02 = q01 * p2 - q02 * p1, q02 * p0 - q00 * p2, q00 * p1 - q01 * p0
    w11, w12 = q12 * p0 - q10 * p2, q10 * p1 - q11 * p0
    w22 = q20 * p1 - q21 * p0
    A00 = a00 + 2.0 * s00 - w00
    A11 = a11 + 2.0 * s11 - w11
    A22 = a22 + 2.0 * s22 - w22
    A01 = a01 + s01 + s10 - w01
    A02 = a02 + s02 + s20 - w02
    A12 = a12 + s12 + s21 - w12
    out[j, 0, 0] += A00
    out[j, 1, 1] += A11
    out[j, 2, 2] += A22
    out[j, 0, 1] += A01
    out[j, 1, 0] += A01
    out[j, 0, 2] += A02
    out[j, 2, 0] += A02
    out[j, 1, 2] += A12
    out[j, 2, 1] += A12
    B00, B01, B02 = b00 + q00, b01 + q01, b02 + q02
    B10, B11, B12 = b10 + q10, b11 + q11, b12 + q12
    B20, B21, B22 = b20 + q20, b21 + q21, b22 + q22
    out[j, 0, 3] += B00
    out[j, 0, 4] += B01
    out[j, 0, 5] += B02
    out[j, 1, 3] += B10
    out[j, 1, 4] += B11
    out[j, 1, 5] += B12
    out[j, 2, 3] += B20
    out[j, 2, 4] += B21
    out[j, 2, 5] += B22
    out[j, 3, 0] += B00
    out[j, 4, 0] += B01
    out[j, 5, 0] += B02
    out[j, 3, 1] += B10
    out[j, 4, 1] += B11
    out[j, 5, 1] += B12
    out[j, 3, 2] += B20
    out[j, 4, 2] += B21
    out[j, 5, 2] += B22
    out[j, 3, 3] += c00
    out[j, 3, 4] += c01
    out[j, 3, 5] += c02
    out[j, 4, 3] += c10
    out[j, 4, 4] += c11
    out[j, 4, 5] += c12
    out[j, 5, 3] += c20
    out[j, 5, 4] += c21
    out[j, 5, 5] += c22


@_no_alloc
def _aba_into(
    x: np.ndarray, tau: np.ndarray, tree: Tree, ws: Workspace, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """Joint accelerations of ``(D(q) + diag(armature)) qdd + C qd + G = tau`` for the state
    ``x = [q, qd, ...]``, written into ``out[n:2n]`` (Featherstone's articulated-body
    algorithm in the joint frames). Row n of ``ws.v`` and ``ws.a`` is the fixed base."""
    n = tree.parent.shape[0]
    parent, jtype, axis = tree.parent, tree.jtype, tree.axis
    R, p, v, c, IA, pA, U = ws.R, ws.p, ws.v, ws.c, ws.IA, ws.pA, ws.U
    D, u, acc, Ia, f6 = ws.D, ws.u, ws.a, ws.Ia, ws.f6
    I6 = tree.inertia6
    for k in range(6):
        v[n, k] = 0.0
        acc[n, k] = 0.0 if k < 3 else -tree.gravity[k - 3]
    for i in range(n):  # velocities, bias accelerations and forces, root to leaves
        _placement_into(i, x[i], tree, R, p)
        j = parent[i] if parent[i] >= 0 else n
        _motion_to_child(R, p, i, v, j, v, i)
        w = x[n + i]
        off = 0 if jtype[i] == REVOLUTE else 3
        s0, s1, s2 = axis[i, 0] * w, axis[i, 1] * w, axis[i, 2] * w
        v[i, off] += s0
        v[i, off + 1] += s1
        v[i, off + 2] += s2
        # c = v x (S qd): S qd is angular (revolute) or linear (prismatic)
        w0, w1, w2, l0, l1, l2 = v[i, 0], v[i, 1], v[i, 2], v[i, 3], v[i, 4], v[i, 5]
        if off == 0:
            c[i, 0] = w1 * s2 - w2 * s1
            c[i, 1] = w2 * s0 - w0 * s2
            c[i, 2] = w0 * s1 - w1 * s0
            c[i, 3] = l1 * s2 - l2 * s1
            c[i, 4] = l2 * s0 - l0 * s2
            c[i, 5] = l0 * s1 - l1 * s0
        else:
            c[i, 0] = 0.0
            c[i, 1] = 0.0
            c[i, 2] = 0.0
            c[i, 3] = w1 * s2 - w2 * s1
            c[i, 4] = w2 * s0 - w0 * s2
            c[i, 5] = w0 * s1 - w1 * s0
        for r in range(6):  # f6 = I v ; IA = I
            s = 0.0
            for k in range(6):
                e = I6[i, r, k]
                IA[i, r, k] = e
                s += e * v[i, k]
            f6[r] = s
        n0, n1, n2, g0, g1, g2 = f6[0], f6[1], f6[2], f6[3], f6[4], f6[5]
        pA[i, 0] = w1 * n2 - w2 * n1 + l1 * g2 - l2 * g1  # v x* (I v)
        pA[i, 1] = w2 * n0 - w0 * n2 + l2 * g0 - l0 * g2
        pA[i, 2] = w0 * n1 - w1 * n0 + l0 * g1 - l1 * g0
        pA[i, 3] = w1 * g2 - w2 * g1
        pA[i, 4] = w2 * g0 - w0 * g2
        pA[i, 5] = w0 * g1 - w1 * g0
    for i in range(n - 1, -1, -1):  # articulated inertias, leaves to root
        off = 0 if jtype[i] == REVOLUTE else 3
        a0, a1, a2 = axis[i, 0], axis[i, 1], axis[i, 2]
        for r in range(6):
            U[i, r] = IA[i, r, off] * a0 + IA[i, r, off + 1] * a1 + IA[i, r, off + 2] * a2
        d = tree.armature[i] + U[i, off] * a0 + U[i, off + 1] * a1 + U[i, off + 2] * a2
        uu = tau[i] - (pA[i, off] * a0 + pA[i, off + 1] * a1 + pA[i, off + 2] * a2)
        D[i] = d
        u[i] = uu
        j = parent[i]
        if j >= 0:
            inv_d = 1.0 / d
            for r in range(6):
                ur = U[i, r] * inv_d
                for k in range(6):
                    Ia[r, k] = IA[i, r, k] - ur * U[i, k]
            for r in range(6):
                s = pA[i, r] + U[i, r] * (uu * inv_d)
                for k in range(6):
                    s += Ia[r, k] * c[i, k]
                f6[r] = s
            _force_to_parent_add(R, p, i, f6, pA, j)
            _inertia_to_parent_add(R, p, i, Ia, IA, j)
    for i in range(n):  # accelerations, root to leaves
        j = parent[i] if parent[i] >= 0 else n
        _motion_to_child(R, p, i, acc, j, acc, i)
        s = u[i]
        for k in range(6):
            acc[i, k] += c[i, k]
            s -= U[i, k] * acc[i, k]
        qdd = s / D[i]
        out[n + i] = qdd
        off = 0 if jtype[i] == REVOLUTE else 3
        acc[i, off] += axis[i, 0] * qdd
        acc[i, off + 1] += axis[i, 1] * qdd
        acc[i, off + 2] += axis[i, 2] * qdd


@njit(cache=True, error_model="numpy")
def aba(
    q: np.ndarray, qd: np.ndarray, tau: np.ndarray, tree: Tree
) -> np.ndarray:  # pragma: no cover - compiled
    """Joint accelerations of ``(D(q) + diag(armature)) qdd + C qd + G = tau``."""
    n = q.shape[0]
    x = np.empty(2 * n)
    x[:n] = q
    x[n:] = qd
    out = np.empty(2 * n)
    _aba_into(x, tau, tree, workspace(n), out)
    return out[n:].copy()


@njit(cache=True, error_model="numpy")
def frame_kinematics(
    q: np.ndarray, frame_joint: int, frame_rot: np.ndarray, frame_pos: np.ndarray, tree: Tree
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """World position (3), rotation (3 x 3) and world-aligned Jacobian (6 x n, linear rows
    first, as Pinocchio's LOCAL_WORLD_ALIGNED) of a frame attached to ``frame_joint`` (index
    into the kernel's joints, -1 for the world) with placement (frame_rot, frame_pos)."""
    n = q.shape[0]
    parent, jtype, axis = tree.parent, tree.jtype, tree.axis
    Rw = np.empty((n, 3, 3))
    pw = np.empty((n, 3))
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    for i in range(n):
        _placement_into(i, q[i], tree, R, p)
        j = parent[i]
        for a in range(3):
            if j < 0:
                pw[i, a] = p[i, a]
                for b in range(3):
                    Rw[i, a, b] = R[i, a, b]
                continue
            pw[i, a] = (
                pw[j, a] + Rw[j, a, 0] * p[i, 0] + Rw[j, a, 1] * p[i, 1] + Rw[j, a, 2] * p[i, 2]
            )
            for b in range(3):
                Rw[i, a, b] = (
                    Rw[j, a, 0] * R[i, 0, b] + Rw[j, a, 1] * R[i, 1, b] + Rw[j, a, 2] * R[i, 2, b]
                )
    Rf = np.empty((3, 3))
    pf = np.empty(3)
    if frame_joint >= 0:
        f = frame_joint
        for a in range(3):
            pf[a] = pw[f, a]
            for b in range(3):
                pf[a] += Rw[f, a, b] * frame_pos[b]
                Rf[a, b] = (
                    Rw[f, a, 0] * frame_rot[0, b]
                    + Rw[f, a, 1] * frame_rot[1, b]
                    + Rw[f, a, 2] * frame_rot[2, b]
                )
    else:
        for a in range(3):  # loops: a slice copy compiles numba's shape-mismatch message
            pf[a] = frame_pos[a]
            for b in range(3):
                Rf[a, b] = frame_rot[a, b]
    J = np.zeros((6, n))
    k = frame_joint
    while k >= 0:
        ax0 = Rw[k, 0, 0] * axis[k, 0] + Rw[k, 0, 1] * axis[k, 1] + Rw[k, 0, 2] * axis[k, 2]
        ax1 = Rw[k, 1, 0] * axis[k, 0] + Rw[k, 1, 1] * axis[k, 1] + Rw[k, 1, 2] * axis[k, 2]
        ax2 = Rw[k, 2, 0] * axis[k, 0] + Rw[k, 2, 1] * axis[k, 1] + Rw[k, 2, 2] * axis[k, 2]
        if jtype[k] == REVOLUTE:
            d0, d1, d2 = pf[0] - pw[k, 0], pf[1] - pw[k, 1], pf[2] - pw[k, 2]
            J[0, k] = ax1 * d2 - ax2 * d1
            J[1, k] = ax2 * d0 - ax0 * d2
            J[2, k] = ax0 * d1 - ax1 * d0
            J[3, k], J[4, k], J[5, k] = ax0, ax1, ax2
        else:
            J[0, k], J[1, k], J[2, k] = ax0, ax1, ax2
        k = parent[k]
    return pf, Rf, J


@_no_alloc
def _electric_derivative_into(
    x: np.ndarray, u: np.ndarray, tree: Tree, drive: Drive, ws: Workspace, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``out = xdot`` of the electric arm for the circuit input ``u = v - phi`` (docs/model.md).
    The friction is ``fv qd + fc tanh(qd / FRICTION_EPS)``, as
    :meth:`voltarm.plants.ElectricModel.friction`."""
    n = u.shape[0]
    tau = ws.tau
    for k in range(n):
        w = x[n + k]
        current = x[2 * n + k]
        friction = drive.fv[k] * w
        if drive.fc[k] != 0.0:
            friction += drive.fc[k] * np.tanh(w / FRICTION_EPS)
        tau[k] = drive.km_r[k] * current - drive.b_r2[k] * w - friction
        out[k] = w
        out[2 * n + k] = (u[k] - drive.res[k] * current - drive.kb_r[k] * w) * drive.inv_l[k]
    _aba_into(x, tau, tree, ws, out)


@njit(cache=True, error_model="numpy")
def electric_derivative(
    x: np.ndarray, u: np.ndarray, tree: tuple, drive: tuple
) -> np.ndarray:  # pragma: no cover - compiled
    """``xdot`` of the electric arm for the circuit input ``u = v - phi`` (docs/model.md).

    The entry points called from Python (this one, :func:`rk4`, :func:`advance_period`) take
    the :class:`Tree` and the :class:`Drive` as plain tuples:
    numba types a named tuple argument in Python, at about 0.4 us per field and call.
    """
    out = np.empty(x.shape[0])
    _electric_derivative_into(x, u, Tree(*tree), Drive(*drive), workspace(u.shape[0]), out)
    return out


@_no_alloc
def rk4_into(
    y: np.ndarray,
    u: np.ndarray,
    h: float,
    substeps: int,
    tree: Tree,
    drive: Drive,
    ws: Workspace,
) -> None:  # pragma: no cover - compiled
    """Advance y in place by ``substeps`` classic RK4 steps of length h, u held."""
    m = y.shape[0]
    stage = ws.stage
    k1, k2, k3, k4 = ws.k[0], ws.k[1], ws.k[2], ws.k[3]
    half = 0.5 * h
    sixth = h / 6.0
    for _ in range(substeps):
        _electric_derivative_into(y, u, tree, drive, ws, k1)
        for i in range(m):
            stage[i] = y[i] + half * k1[i]
        _electric_derivative_into(stage, u, tree, drive, ws, k2)
        for i in range(m):
            stage[i] = y[i] + half * k2[i]
        _electric_derivative_into(stage, u, tree, drive, ws, k3)
        for i in range(m):
            stage[i] = y[i] + h * k3[i]
        _electric_derivative_into(stage, u, tree, drive, ws, k4)
        for i in range(m):
            y[i] += sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@njit(cache=True, error_model="numpy")
def rk4(
    x: np.ndarray, u: np.ndarray, h: float, substeps: int, tree: tuple, drive: tuple
) -> np.ndarray:  # pragma: no cover - compiled
    """``substeps`` classic RK4 steps of length h from x with the circuit input u held."""
    y = x.copy()
    rk4_into(y, u, h, substeps, Tree(*tree), Drive(*drive), workspace(u.shape[0]))
    return y


@_no_alloc
def amplifier_into(v: np.ndarray, v_max: np.ndarray, out: np.ndarray) -> bool:  # pragma: no cover
    """``out = clip(v, -v_max, v_max)``, the voltage the amplifier applies; False if some
    ``v`` is not finite."""
    finite = True
    for k in range(v.shape[0]):
        finite = finite and np.isfinite(v[k])
        out[k] = min(max(v[k], -v_max[k]), v_max[k])
    return finite


@_no_alloc
def advance_period_into(
    y: np.ndarray,
    v: np.ndarray,
    phi: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    h: float,
    substeps: int,
    tree: Tree,
    drive: Drive,
    ws: Workspace,
) -> int:  # pragma: no cover - compiled
    """One sampling period, in place: the circuit sees the applied voltage ``v`` (after
    :func:`amplifier_into`) minus ``phi``, RK4 advances y; then y is checked.

    Returns:
        A :class:`voltarm.status.Status` code: ``OK``, ``NON_FINITE_STATE``, or ``JOINT_LIMIT``
        (a joint outside ``[lower, upper]`` by more than :data:`LIMIT_TOLERANCE`).
    """
    n = v.shape[0]
    u = ws.u_in
    for k in range(n):
        u[k] = v[k] - phi[k]
    rk4_into(y, u, h, substeps, tree, drive, ws)
    for k in range(y.shape[0]):
        if not np.isfinite(y[k]):
            return _NON_FINITE_STATE
    for k in range(n):
        if y[k] < lower[k] - LIMIT_TOLERANCE or y[k] > upper[k] + LIMIT_TOLERANCE:
            return _JOINT_LIMIT
    return _OK


@njit(cache=True, error_model="numpy")
def advance_period(
    x: np.ndarray,
    v: np.ndarray,
    phi: np.ndarray,
    v_max: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    h: float,
    substeps: int,
    tree: tuple,
    drive: tuple,
) -> tuple[np.ndarray, int]:  # pragma: no cover - compiled
    """The amplifier, then :func:`advance_period_into` on a copy of x: the new state and the
    status (the compiled plant's :meth:`~voltarm.plants.CompiledArm.advance`)."""
    applied = np.empty(v.shape[0])
    amplifier_into(v, v_max, applied)
    y = x.copy()
    status = advance_period_into(y, applied, phi, lower, upper, h, substeps, Tree(*tree),
                         Drive(*drive), workspace(v.shape[0]))  # fmt: skip
    return y, status
