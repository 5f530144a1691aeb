"""Before a run: can the arm follow the whole desired path, away from singularities?"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from voltarm.errors import TrajectoryError
from voltarm.robot.task import Task

if TYPE_CHECKING:
    from voltarm.robot.model import Robot

FloatArray = np.ndarray


@dataclass(frozen=True)
class PathCheck:
    """Inverse kinematics along the path.

    Attributes:
        times: Instants checked [s].
        q: Joint positions found at each instant.
        sigma_min: Smallest singular value of the task Jacobian there [m/rad].
        residual: Task error left by inverse kinematics there.
    """

    times: FloatArray
    q: FloatArray
    sigma_min: FloatArray
    residual: FloatArray


def check_path(
    task: Task,
    times: FloatArray,
    points: FloatArray,
    q0: FloatArray,
    singular_value_min: float = 1e-3,
    tolerance: float = 1e-6,
) -> PathCheck:
    """Follow the desired path by inverse kinematics, each instant starting from the last.

    Args:
        task: The tracked coordinates (a pose task also holds its fixed orientation).
        times: Instants [s], increasing.
        points: Desired tool points at those instants [m], (N, 3).
        q0: Joint positions at the first instant.
        singular_value_min: Refuse a path where the task Jacobian's smallest singular value
            falls below this [m/rad].
        tolerance: Largest task error that counts as reached.

    Returns:
        What was found along the path.

    Raises:
        TrajectoryError: The first instant where the path is out of reach (within the joint
            limits) or too close to a singularity, with the time and the point.
    """
    q = np.array(q0, dtype=float)
    qs, sig, res = [], [], []
    for t, x_d in zip(times, points, strict=True):
        q, err = task.solve(x_d, q, tol=tolerance * 1e-3)
        where = f"at t = {t:.3f} s (X_d = {np.round(x_d, 4).tolist()} m)"
        if err > tolerance:
            raise TrajectoryError(
                f"the desired path is out of reach {where}: inverse kinematics of "
                f"{task.robot.end_effector!r} stops {err:.3g} short within the joint limits"
                + task.robot.axis_hint(q)
            )
        _, _, J = task.kinematics(q)
        s = float(np.linalg.svd(J, compute_uv=False)[-1])
        if s < singular_value_min:
            raise TrajectoryError(
                f"the desired path passes through a singularity {where}: the smallest singular "
                f"value of the task Jacobian is {s:.3g} < {singular_value_min:g} "
                "(monitor.singular_value_min)" + task.robot.axis_hint(q)
            )
        qs.append(q.copy())
        sig.append(s)
        res.append(err)
    return PathCheck(np.asarray(times), np.array(qs), np.array(sig), np.array(res))


def ready_configurations(
    task: Task, samples: int = 400, seed: int = 0, margin: float = 0.1, count: int = 8
) -> list[FloatArray]:
    """Candidate starting configurations, best first: the neutral one and a seeded sample inside
    the joint limits, ranked by the smallest singular value of the task Jacobian.

    A candidate keeps ``margin`` (a share of each joint's range) from every limit; a joint without
    limits is sampled in ``[-pi, pi]``. Candidates whose task point is above the first joint
    (not down through the table the arm stands on) come first when there are any; among them the
    ranking prefers dexterity (a large smallest singular value: far from singularities, the tool
    point off every joint axis). The caller keeps the first from which its path is reachable.

    Args:
        task: The tracked coordinates.
        samples: Random configurations tried.
        seed: Their seed (the result is deterministic).
        margin: Distance kept from the limits, as a share of each range.
        count: How many candidates to return of each kind (above the first joint, and not).
    """
    robot = task.robot
    lower = np.where(np.isfinite(robot.lower_limits), robot.lower_limits, -np.pi)
    upper = np.where(np.isfinite(robot.upper_limits), robot.upper_limits, np.pi)
    span = upper - lower
    lo, hi = lower + margin * span, upper - margin * span
    rng = np.random.default_rng(seed)
    candidates = [np.clip(robot.neutral(), lo, hi)]
    candidates += list(rng.uniform(lo, hi, size=(samples, robot.nv)))
    base_height = _first_joint_height(robot)
    scored = []
    for q in candidates:
        X, _, J = task.kinematics(q)
        up = bool(X[2] > base_height)
        scored.append((up, float(np.linalg.svd(J, compute_uv=False)[-1]), q))
    scored.sort(key=lambda item: -item[1])
    above = [q for up, _, q in scored if up]
    below = [q for up, _, q in scored if not up]
    return above[:count] + below[:count]


def _first_joint_height(robot: Robot) -> float:
    """Height [m] of the first moving joint's origin in the world (at the neutral configuration)."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.neutral())
    return float(data.oMi[1].translation[2]) if model.njoints > 1 else 0.0


def path_indices(check: PathCheck, count: int = 16) -> list[int]:
    """Up to ``count`` instants evenly along the checked path (not the first), without the ones
    whose configuration repeats an earlier one (a closed path comes back to its start)."""
    n = len(check.times)
    if n < 2:
        return []
    picked: list[int] = []
    for i in sorted({round(i) for i in np.linspace(0, n - 1, count + 1)[1:]}):
        seen = [check.q[0], *(check.q[j] for j in picked)]
        if all(np.max(np.abs(check.q[i] - q)) > 1e-6 for q in seen):
            picked.append(i)
    return picked
