"""The record of a run as the loop fills it: one segment of per-tick rows, every r-th kept.

A run is simulated in segments of at most ``segment_ticks`` ticks. The tick drivers write each
tick's plant state and voltages (:data:`PLANT_SIGNALS`) and the controller's telemetry into
per-tick arrays that hold one segment; after the segment, :meth:`Recorder.keep` copies every
``record_every``-th tick into the record, which :meth:`Recorder.result` hands out as a
:class:`~voltarm.sim.result.SimResult`. Memory is the record's plus one segment's, whatever the
duration. With a sensor between plant and controller (:meth:`Recorder.measure_truth`), the
controller's view of ``X, e, ed, edd`` is kept as ``*_measured`` and the record's own are the
plant's (:mod:`voltarm.sim.truth`). For a controller with an estimator of the lumped
uncertainty (:meth:`Recorder.measure_lumped`), the record has that uncertainty, ``psi``, from
the plant's true state (:mod:`voltarm.sim.lumped`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from voltarm.sim.lumped import PSI, LumpedTruth
from voltarm.sim.result import SimResult
from voltarm.sim.truth import MEASURED, TaskTruth

FloatArray = np.ndarray

#: What the tick drivers write per tick, (n,) each: the state at the tick, the commanded and
#: the applied voltage over the period.
PLANT_SIGNALS = ("q", "qd", "I", "v_cmd", "v")
#: What the tick drivers write too for the state's blocks after ``I``, (n,) each: the winding
#: temperatures (``motors.thermal``) as ``temperature`` [°C], the housings' (two thermal
#: nodes) as ``housing_temperature`` [°C], the LuGre bristle deflections
#: (``motors.lugre``) as ``bristle`` [rad, at the motor shafts].
BLOCK_SIGNALS = {"T": "temperature", "Th": "housing_temperature", "z": "bristle"}


def state_signals(state_blocks: tuple[str, ...]) -> tuple[str, ...]:
    """The record's names of a plant's state blocks after ``q, qd, I`` (:data:`BLOCK_SIGNALS`)."""
    return tuple(BLOCK_SIGNALS[b] for b in state_blocks[3:])


#: What the path and the disturbances give per tick: (3,) each, and ``phi`` (n,).
PATH_SIGNALS = ("X_d", "V_d", "A_d", "phi")


def record_row_bytes(n: int, telemetry: dict[str, FloatArray], extra_plant: int = 0) -> int:
    """Bytes of one recorded row: t, X_d, V_d, A_d, phi, q, qd, I, v_cmd, v, ``extra_plant``
    more signals of n (:func:`state_signals`, the lumped uncertainty ``psi``) and the
    controller's telemetry."""
    floats = 1 + 9 + (6 + extra_plant) * n + sum(int(np.size(a)) for a in telemetry.values())
    return 8 * floats


class Recorder:
    """The per-tick rows of one segment and the record kept from them.

    Args:
        n: Joints. telemetry: The controller's telemetry arrays (a row of each per tick).
        ticks: Ticks in the run. record_every: Keep every this many-th tick (>= 1).
        segment_ticks: Ticks per segment. extra_plant: Plant signals (n,) the drivers write
            beside :data:`PLANT_SIGNALS` (:func:`state_signals`).

    Attributes:
        logs: The drivers' per-tick arrays of :data:`PLANT_SIGNALS`, (segment, n).
        tel_logs: The controller's per-tick telemetry, (segment, ...).
        segment: Every per-tick array of the segment by signal name (the path's too).
        kept: The record: every signal at ticks 0, r, 2r, ...
    """

    def __init__(
        self, n: int, telemetry: dict[str, FloatArray], ticks: int, record_every: int,
        segment_ticks: int, extra_plant: tuple[str, ...] = (),
    ) -> None:  # fmt: skip
        self.every = max(1, int(record_every))
        self.segment_ticks = max(1, min(ticks, int(segment_ticks)))
        self.telemetry = telemetry
        S, M = self.segment_ticks, -(-ticks // self.every)
        self.extra_plant = tuple(extra_plant)
        plant = PLANT_SIGNALS + self.extra_plant
        self.logs: dict[str, FloatArray] = {name: np.empty((S, n)) for name in plant}
        self.tel_logs = {name: np.empty((S, *np.shape(a))) for name, a in telemetry.items()}
        self.kept: dict[str, FloatArray] = {
            "X_d": np.empty((M, 3)), "V_d": np.empty((M, 3)), "A_d": np.empty((M, 3)),
            "phi": np.empty((M, n)),
            **{name: np.empty((M, n)) for name in plant},
            **{name: np.empty((M, *np.shape(a))) for name, a in telemetry.items()},
        }  # fmt: skip
        self.segment: dict[str, FloatArray] = {**self.logs, **self.tel_logs}
        self.truth: TaskTruth | None = None
        self.lumped: LumpedTruth | None = None

    @property
    def telemetry_pairs(self) -> list[tuple[FloatArray, FloatArray]]:
        """``(per-tick log, telemetry array)`` of every telemetry signal, for the Python loop."""
        return [(self.tel_logs[name], a) for name, a in self.telemetry.items()]

    def measure_truth(self, task: Any, sampling_period: float) -> None:
        """Keep the controller's ``X, e, ed, edd`` as ``*_measured`` and record the plant's own
        (after the compiled tick, if any, was bound to :attr:`segment`'s arrays)."""
        self.truth = TaskTruth(task, sampling_period)
        for name in MEASURED:
            self.kept[f"{name}_measured"] = self.kept.pop(name)
            self.segment[f"{name}_measured"] = self.segment.pop(name)
            self.segment[name] = np.empty_like(self.tel_logs[name])
            self.kept[name] = np.empty_like(self.kept[f"{name}_measured"])

    def measure_lumped(self, lumped: LumpedTruth) -> None:
        """Record ``psi``, the lumped uncertainty of the plant's true state, beside the
        controller's telemetry (:mod:`voltarm.sim.lumped`)."""
        self.lumped = lumped
        self.kept[PSI] = np.empty((self.kept["q"].shape[0], lumped.n))

    def start_segment(self, path: dict[str, FloatArray]) -> None:
        """The segment's :data:`PATH_SIGNALS`, one row per tick."""
        self.segment.update(path)

    def keep(self, k0: int, j_done: int) -> None:
        """Copy rows 0 .. j_done - 1 of the segment that starts at tick k0 into the record."""
        seg, r = self.segment, self.every
        if self.truth is not None and j_done > 0:
            self.truth.fill(self.logs["q"][:j_done], self.logs["qd"][:j_done],
                            seg["X_d"][:j_done], seg["V_d"][:j_done], seg["A_d"][:j_done],
                            {name: seg[name][:j_done] for name in MEASURED})  # fmt: skip
        rows = np.arange((-k0) % r, j_done, r)
        if rows.size == 0:
            return
        dest = (k0 + rows) // r
        for name, arr in seg.items():
            self.kept[name][dest] = arr[rows]
        if self.lumped is not None:  # of the rows kept only: psi at a tick needs that tick
            logs = self.logs
            extra = tuple(logs[name][rows] for name in self.extra_plant)
            self.kept[PSI][dest] = self.lumped.fill(logs["q"][rows], logs["qd"][rows],
                                                    logs["I"][rows], logs["v"][rows],
                                                    seg["phi"][rows], extra)  # fmt: skip

    def kept_rows(self, k0: int, k1: int) -> tuple[int, dict[str, FloatArray]]:
        """The first row of the record kept from ticks ``k0 .. k1 - 1`` and those rows of every
        signal (views of the record), for ``on_segment``."""
        r = self.every
        lo, hi = -(-k0 // r), -(-k1 // r)
        return lo, {name: arr[lo:hi] for name, arr in self.kept.items()}

    def restore_telemetry(self, row: int) -> None:
        """Set the controller's telemetry to the segment's row (after the compiled loop, as the
        Python loop leaves it after its last tick)."""
        for name, arr in self.telemetry.items():
            arr[...] = self.tel_logs[name][row]

    def result(
        self, k_done: int, T: float, x: FloatArray, meta: dict[str, Any], status: str,
        message: str = "", wall: float = 0.0,
    ) -> SimResult:  # fmt: skip
        """The record of ticks ``0 .. k_done - 1`` (every r-th) with the final state x."""
        r = self.every
        m = -(-k_done // r)
        signals: dict[str, FloatArray] = {name: arr[:m] for name, arr in self.kept.items()}
        info = {**meta, "status": status, "ticks": k_done, "wall_time_s": wall}
        if message:
            info["error"] = message
        return SimResult(np.arange(0, k_done, r)[:m] * T, signals, x.copy(), info)
