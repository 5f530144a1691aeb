"""The closed-form SCARA of docs/scara.md, written by hand (independent truth)."""

from __future__ import annotations

import numpy as np

A1, A2 = 0.7, 0.5
M1, M2, M3 = 10.0, 6.0, 2.0
GRAV = 9.81


def position(q: np.ndarray) -> np.ndarray:
    q1, q2, q3 = q
    return np.array(
        [A1 * np.cos(q1) + A2 * np.cos(q1 + q2), A1 * np.sin(q1) + A2 * np.sin(q1 + q2), 0.2 - q3]
    )


def jacobian(q: np.ndarray) -> np.ndarray:
    q1, q2, _ = q
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    return np.array(
        [
            [-A1 * s1 - A2 * s12, -A2 * s12, 0.0],
            [A1 * c1 + A2 * c12, A2 * c12, 0.0],
            [0.0, 0.0, -1.0],
        ]
    )


def jacobian_rate_times(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``Jdot(q, qd) qd``, the tool's acceleration at ``qdd = 0`` [m/s^2]."""
    q1, q2, _ = q
    w1, w12 = qd[0], qd[0] + qd[1]
    return np.array(
        [
            -A1 * np.cos(q1) * w1**2 - A2 * np.cos(q1 + q2) * w12**2,
            -A1 * np.sin(q1) * w1**2 - A2 * np.sin(q1 + q2) * w12**2,
            0.0,
        ]
    )


# m3: the quill's mass, and a point mass on the quill's axis (a payload at the tool) adds to it


def mass_matrix(q: np.ndarray, m3: float = M3) -> np.ndarray:
    c2 = np.cos(q[1])
    d11 = (M1 / 3 + M2 + m3) * A1**2 + (M2 + 2 * m3) * A1 * A2 * c2 + (M2 / 3 + m3) * A2**2
    d12 = (M2 / 3 + m3) * A2**2 + (M2 / 2 + m3) * A1 * A2 * c2
    d22 = (M2 / 3 + m3) * A2**2
    return np.array([[d11, d12, 0.0], [d12, d22, 0.0], [0.0, 0.0, m3]])


def coriolis(q: np.ndarray, qd: np.ndarray, m3: float = M3) -> np.ndarray:
    h = (M2 / 2 + m3) * A1 * A2 * np.sin(q[1])
    return np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2, 0.0])


def gravity(q: np.ndarray, m3: float = M3) -> np.ndarray:
    return np.array([0.0, 0.0, -m3 * GRAV])


def random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = rng.uniform([-2.5, -2.6, 0.0], [2.5, 2.6, 0.4])
    qd = rng.uniform(-1.5, 1.5, size=3)
    return q, qd
