"""Spatial transforms in the joint frames, compiled (numba), for the rigid-body kernels.

A joint's placement in its parent is kept as a rotation ``R[i]`` and a translation ``p[i]``;
motion vectors go to the child, forces and articulated inertias to the parent, the inertias in
3 x 3 blocks (``X^T I X`` with ``X = [[E, 0], [-E [p]x, E]]``), about a third of the flops of the
6 x 6 products. Spatial vectors are ordered (angular, linear), as in Featherstone's book.
"""

from __future__ import annotations

import numpy as np

from voltarm.kernels.jit import no_alloc_inner
from voltarm.kernels.tree import REVOLUTE, Tree


@no_alloc_inner
def placement_into(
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


@no_alloc_inner
def motion_to_child(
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


@no_alloc_inner
def force_to_parent_add(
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


@no_alloc_inner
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


@no_alloc_inner
def inertia_to_parent_add(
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
