"""Desired task-space paths with analytic velocity and acceleration.

Every trajectory maps an array of times ``t`` (N,) to ``(X_d, V_d, A_d)``, each (N, 3) [m, m/s,
m/s^2], vectorised so that the loop evaluates the whole run at once. Before its start and after its
end a trajectory holds its end points at rest.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from voltarm.errors import TrajectoryError

FloatArray = np.ndarray

_PLANES = {
    "xy": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])),
    "yz": (np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),
    "zx": (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])),
    "xz": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])),
}


def _point(value: Sequence[float] | FloatArray, name: str) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise TrajectoryError(f"{name} must be 3 finite numbers [m], got {value!r}")
    return arr


class Trajectory(ABC):
    """A desired path of the task point."""

    @abstractmethod
    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position, velocity and acceleration at times ``t`` (N,), each (N, 3)."""

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The same at one time, each (3,)."""
        x, v, a = self.evaluate(np.array([float(t)]))
        return x[0], v[0], a[0]


class Shifted(Trajectory):
    """Another trajectory moved by a constant offset [m]."""

    def __init__(self, base: Trajectory, offset: Sequence[float] | FloatArray) -> None:
        self.base = base
        self.offset = _point(offset, "offset")

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        x, v, a = self.base.evaluate(t)
        return x + self.offset, v, a


def starting_at(base: Trajectory, start: Sequence[float] | FloatArray) -> Shifted:
    """``base`` moved so that it starts at ``start`` (a relative path)."""
    x0, _, _ = base(0.0)
    return Shifted(base, np.asarray(start, dtype=float) - x0)


class Circle(Trajectory):
    """A circle ``X = c + r (cos th u + sin th w)``, ``th = phase + direction * 2 pi t / period``.

    ``(u, w)`` are the unit axes of ``plane``: xy -> (x, y), yz -> (y, z), zx -> (z, x),
    xz -> (x, z).
    The paper's eq. (33) is ``Circle(center=(0.75, 0.65, 0), radius=0.1, period=6, phase=pi)``:
    ``X_d = [0.75 - 0.1 cos(pi t / 3), 0.65 - 0.1 sin(pi t / 3), 0]``.

    Args:
        center: Circle center [m].
        radius: Radius [m], > 0.
        period: Time of one lap [s], > 0.
        plane: Plane of the circle.
        phase: Angle at t = 0 [rad].
        direction: +1 counter-clockwise about ``u x w``, -1 clockwise.
    """

    def __init__(
        self,
        center: Sequence[float] | FloatArray,
        radius: float,
        period: float,
        plane: str = "xy",
        phase: float = 0.0,
        direction: int = 1,
    ) -> None:
        self.center = _point(center, "circle center")
        if not radius > 0 or not period > 0:
            raise TrajectoryError(f"circle radius and period must be > 0, got {radius}, {period}")
        if plane not in _PLANES:
            raise TrajectoryError(f"circle plane {plane!r}; valid planes: {', '.join(_PLANES)}")
        if direction not in (1, -1):
            raise TrajectoryError(f"circle direction must be 1 or -1, got {direction}")
        self.radius = float(radius)
        self.period = float(period)
        self.plane = plane
        self.phase = float(phase)
        self.direction = int(direction)
        self._u, self._w = _PLANES[plane]

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.asarray(t, dtype=float)
        om = self.direction * 2.0 * np.pi / self.period
        th = self.phase + om * t
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        r, u, w = self.radius, self._u, self._w
        x = self.center + r * (c * u + s * w)
        v = r * om * (-s * u + c * w)
        a = -r * om**2 * (c * u + s * w)
        return x, v, a


def _min_jerk(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its tau-derivatives."""
    tau = np.clip(tau, 0.0, 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


class PointToPoint(Trajectory):
    """Straight moves between successive points, each with minimum-jerk timing, at rest at every
    point for ``dwell`` seconds.

    Args:
        points: At least two points [m].
        segment_duration: Duration of each move [s] (one number, or one per move).
        dwell: Rest at each intermediate point [s].
        start_time: Time the first move begins [s].
    """

    def __init__(
        self,
        points: Sequence[Sequence[float] | FloatArray],
        segment_duration: float | Sequence[float],
        dwell: float = 0.0,
        start_time: float = 0.0,
    ) -> None:
        pts = [_point(p, f"point {i}") for i, p in enumerate(points)]
        if len(pts) < 2:
            raise TrajectoryError("a point-to-point move needs at least two points")
        n_seg = len(pts) - 1
        durations = np.broadcast_to(np.asarray(segment_duration, dtype=float), (n_seg,)).copy()
        if np.any(durations <= 0) or dwell < 0:
            raise TrajectoryError("segment durations must be > 0 and dwell >= 0")
        self.points = np.array(pts)
        self.durations = durations
        self.dwell = float(dwell)
        starts = [float(start_time)]
        for d in durations[:-1]:
            starts.append(starts[-1] + float(d) + self.dwell)
        self.starts = np.array(starts)

    @property
    def end_time(self) -> float:
        """Time at which the last move ends [s]."""
        return float(self.starts[-1] + self.durations[-1])

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.asarray(t, dtype=float)
        seg = np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.durations) - 1)
        d = self.durations[seg]
        tau = (t - self.starts[seg]) / d
        s, ds, dds = _min_jerk(tau)
        moving = ((tau > 0.0) & (tau < 1.0)).astype(float)
        delta = self.points[seg + 1] - self.points[seg]
        x = self.points[seg] + s[:, None] * delta
        v = (moving * ds / d)[:, None] * delta
        a = (moving * dds / d**2)[:, None] * delta
        return x, v, a


class Line(PointToPoint):
    """A straight line from ``start`` to ``end`` in ``duration`` seconds, minimum-jerk timing."""

    def __init__(
        self,
        start: Sequence[float] | FloatArray,
        end: Sequence[float] | FloatArray,
        duration: float,
        start_time: float = 0.0,
    ) -> None:
        super().__init__([start, end], duration, 0.0, start_time)


class Waypoints(Trajectory):
    """A smooth path through waypoints: a C2 cubic spline per axis, at rest at both ends.

    Args:
        points: Waypoints [m], at least two.
        times: Strictly increasing times of the waypoints [s].
    """

    def __init__(
        self, points: Sequence[Sequence[float] | FloatArray], times: Sequence[float] | FloatArray
    ) -> None:
        pts = np.array([_point(p, f"waypoint {i}") for i, p in enumerate(points)])
        ts = np.asarray(times, dtype=float)
        if len(pts) < 2 or ts.shape != (len(pts),):
            raise TrajectoryError("waypoints need at least two points and one time per point")
        if np.any(np.diff(ts) <= 0):
            raise TrajectoryError(f"waypoint times must increase strictly, got {ts.tolist()}")
        self.points = pts
        self.times = ts
        from scipy.interpolate import CubicSpline  # 0.6 s to import: only for waypoints

        self._spline = CubicSpline(ts, pts, axis=0, bc_type="clamped")
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        t = np.asarray(t, dtype=float)
        inside = ((t >= self.times[0]) & (t <= self.times[-1]))[:, None]
        tc = np.clip(t, self.times[0], self.times[-1])
        x = self._spline(tc)
        v = np.where(inside, self._d1(tc), 0.0)
        a = np.where(inside, self._d2(tc), 0.0)
        return x, v, a
