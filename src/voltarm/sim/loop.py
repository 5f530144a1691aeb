"""The discrete-time loop: controller at the ticks, zero-order hold, RK4 plant in between.

One driver (:func:`simulate`) runs any :class:`~voltarm.plants.Plant` with any
:class:`~voltarm.sim.controller.Controller`: the ticks go in chunks either through Python
(:class:`~voltarm.sim.ticks.PythonTicks`: the controller's ``step``, the plant's ``advance``) or
through the compiled loop (:class:`~voltarm.sim.ticks.CompiledTicks`,
:func:`voltarm.kernels.loop.closed_loop`); both return at the first problem with a
:class:`~voltarm.status.Status`, and the driver alone calls back, reports progress and turns a
status into its exception (:func:`voltarm.sim.stops.stop_error`). The record is filled segment
by segment (:class:`~voltarm.sim.recorder.Recorder`).

Time is counted in integer ticks ``k``; the tick time is ``t_k = k T``, never a running sum
(:mod:`voltarm.sim.timing`). The first controller update happens at ``t = 0`` with the initial
state (as Drake's periodic discrete updates do). Over ``[t_k, t_{k+1})`` the applied voltage and
the disturbance are held constant and the plant is integrated with ``substeps`` RK4 steps of
``T / substeps`` (dm_control's ``compute_n_steps``: the plant step must divide the sampling
period).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.disturbances import Disturbance, total
from voltarm.errors import RunInterruptedError, SimulationError
from voltarm.kernels import loop as compiled_loop
from voltarm.plants import CompiledPlant, Plant
from voltarm.sim.controller import Controller
from voltarm.sim.lumped import lumped_truth
from voltarm.sim.recorder import Recorder, state_signals
from voltarm.sim.result import SimResult
from voltarm.sim.ticks import (
    Callbacks,
    CompiledTicks,
    Cursor,
    ProgressFn,
    PythonTicks,
    TickFn,
    chunk_ticks,
    run_segment,
)
from voltarm.sim.timing import check_periods, check_plant_steps, compute_substeps, compute_ticks
from voltarm.sim.truth import MEASURED
from voltarm.trajectories import Trajectory
from voltarm.uncertainty import Sensor

__all__ = ["SEGMENT_TICKS", "ProgressFn", "SegmentFn", "TickFn", "simulate"]

FloatArray = np.ndarray
#: ``on_segment(first_row, rows, meta)``: a segment's rows of the record, kept (streaming).
SegmentFn = Callable[[int, dict[str, FloatArray], dict[str, Any]], None]

#: Ticks simulated per segment: the per-tick work arrays hold one segment, the record keeps
#: every ``record_every``-th tick of each, so memory is bounded whatever the duration.
SEGMENT_TICKS = 50_000


def simulate(
    plant: Plant, controller: Controller, trajectory: Trajectory,
    disturbances: Sequence[Disturbance] = (), *, duration: float, sampling_period: float,
    substeps: int, x0: FloatArray, check_joint_limits: bool = True,
    singular_value_min: float = 0.0, sensor: Sensor | None = None,
    progress: ProgressFn | None = None, progress_every: int = 250,
    on_tick: TickFn | None = None, on_tick_every: int = 1, meta: dict[str, Any] | None = None,
    compiled: bool = True, record_every: int = 1, segment_ticks: int = SEGMENT_TICKS,
    on_segment: SegmentFn | None = None,
) -> SimResult:  # fmt: skip
    """Run the closed loop and record every signal at every tick.

    When the plant is a :class:`~voltarm.plants.CompiledPlant` and the controller offers a
    compiled tick (``controller.compiled_tick``; the sensor, ideal or not, is compiled in
    :mod:`voltarm.kernels.sensor`), the ticks run in :func:`voltarm.kernels.loop.closed_loop`;
    otherwise in Python. Either way they run in chunks between the callbacks, and both give
    the same record (the tests compare them).

    Args:
        plant: The plant (any :class:`~voltarm.plants.Plant`).
        controller: The voltage controller (reset before the run), built for ``sampling_period``.
        trajectory: The desired task path.
        disturbances: Disturbance voltages added in the armature circuits.
        duration: Simulated time [s], a whole number of sampling periods. sampling_period: T [s].
        substeps: RK4 steps per period (for an experiment, :func:`voltarm.sim.step_size.
            plant_step` chooses them).
        x0: Initial state ``[q, qd, I]``.
        check_joint_limits: Stop when a joint leaves its position limits.
        singular_value_min: Stop when the controller's ``sigma_min`` telemetry (the smallest
            singular value of its task Jacobian) falls below this [m/rad].
        sensor: What the controller measures of ``q, qd`` (noise, quantisation, delay); the
            record keeps the true state.
        progress: Called as ``progress(ticks_done, ticks_total)`` every ``progress_every`` ticks.
        on_tick: Called as ``on_tick(k, t, q, X_d)`` after each chunk of ``on_tick_every``
            ticks (live view), for the chunk's last tick k, with q after tick k.
        meta: Extra metadata to store in the result.
        compiled: Use the compiled loop where it applies (False: always the Python loop).
        record_every: Keep every this many-th tick in the record (1: every tick).
        segment_ticks: Ticks simulated per segment (memory: the record's plus one segment's).
        on_segment: Called as ``on_segment(first_row, rows, meta)`` after each segment's rows
            are kept: ``rows`` maps every signal to its record rows ``first_row ..`` (views of
            the record), ``meta`` is the run's metadata (:mod:`voltarm.sim.stream`).

    Raises:
        TimingError: If the timing does not fit, or the controller (or a plant with a fixed
            step) was built for another sampling period.
        NonFiniteStateError: If the state becomes non-finite (:class:`~voltarm.errors.
            NonFiniteVoltageError`: the voltage); ``.result`` holds the record up to that tick.
        JointLimitError: If a joint leaves its limits; ``.result`` holds the partial record.
        SingularityError: If the arm comes too close to a singularity; likewise.
        RunInterruptedError: On Ctrl-C (or SIGTERM turned into it); ``.result`` holds the ticks
            finished.
    """
    T = float(sampling_period)
    substeps = compute_substeps(T, substeps=substeps)
    N = compute_ticks(duration, T)
    check_periods(T, substeps, controller, plant)
    check_plant_steps(N, substeps)
    x = plant.check_state(x0).copy()
    controller.reset()
    if sensor is not None:
        sensor.reset()
    rec = Recorder(plant.n, controller.telemetry, N, record_every, segment_ticks,
                   state_signals(plant.state_blocks))  # fmt: skip
    cursor = Cursor()
    ticks = _driver(plant, controller, sensor, x, T, substeps, check_joint_limits,
                    singular_value_min, rec, cursor, compiled)  # fmt: skip
    calls = Callbacks(progress, progress_every, on_tick, on_tick_every)
    info = _meta(plant, controller, T, substeps, duration, N, rec.every, meta, ticks)
    run = _Run(plant, trajectory, tuple(disturbances), T, N, singular_value_min, calls,
               on_segment, info)  # fmt: skip
    return run.go(ticks, rec, cursor, chunk_ticks(substeps))


def _driver(
    plant: Plant, controller: Controller, sensor: Sensor | None, x: FloatArray, T: float,
    substeps: int, check_joint_limits: bool, singular_value_min: float, rec: Recorder,
    cursor: Cursor, compiled: bool,
) -> PythonTicks | CompiledTicks:  # fmt: skip
    """The compiled loop when the plant and the controller offer it, else the Python loop (and,
    behind a sensor, the record's true task signals beside the controller's; for a controller
    with an estimator of the lumped uncertainty, that uncertainty, ``psi``)."""
    measure = None if sensor is None or sensor.ideal else sensor.measure
    kernel = None
    if compiled and isinstance(plant, CompiledPlant):
        kernel = compiled_loop.with_sensor(controller.compiled_tick(rec.segment), sensor)
    task = getattr(controller, "task", None)
    if (
        measure is not None
        and task is not None
        and all(k in controller.telemetry for k in MEASURED)
    ):
        rec.measure_truth(task, T)
    lumped = lumped_truth(plant, controller)
    if lumped is not None:
        rec.measure_lumped(lumped)
    if kernel is not None:
        assert isinstance(plant, CompiledPlant)
        temperature = rec.logs.get("temperature", rec.logs["I"])  # unused without heating
        housing = rec.logs.get("housing_temperature", rec.logs["I"])  # unused with one node
        bristle = rec.logs.get("bristle", rec.logs["I"])  # unused without LuGre
        state_log = (rec.logs["q"], rec.logs["qd"], rec.logs["I"], rec.logs["v"], temperature,
                     housing, bristle)  # fmt: skip
        return CompiledTicks(plant, kernel, x, T, substeps, check_joint_limits,
                             singular_value_min, state_log)  # fmt: skip
    return PythonTicks(plant, controller, measure, x, T, substeps, check_joint_limits,
                       singular_value_min, rec.logs, rec.telemetry_pairs, cursor)  # fmt: skip


def _meta(
    plant: Plant, controller: Controller, T: float, substeps: int, duration: float, N: int,
    record_every: int, meta: dict[str, Any] | None, ticks: PythonTicks | CompiledTicks,
) -> dict[str, Any]:  # fmt: skip
    """The run's metadata: the plant's description, the timing, the caller's ``meta``, and the
    loop and plant backend actually used (which the caller's cannot override)."""
    description = plant.description.meta()
    info: dict[str, Any] = {
        **description, "controller": controller.name, "sampling_period": T,
        "substeps": substeps, "duration": float(duration), "ticks_planned": N,
        "record_every": record_every, **(meta or {}),
    }  # fmt: skip
    info["loop"] = "compiled" if isinstance(ticks, CompiledTicks) else "python"
    info["plant_backend"] = description["plant_backend"]
    if "plant_backend_reason" in description:
        info["plant_backend_reason"] = description["plant_backend_reason"]
    return info


@dataclass(frozen=True)
class _Run:
    """One run's segments, from the first tick to the record (or the stop's partial record)."""

    plant: Plant
    trajectory: Trajectory
    disturbances: tuple[Disturbance, ...]
    T: float
    N: int
    singular_value_min: float
    calls: Callbacks
    on_segment: SegmentFn | None
    meta: dict[str, Any]

    def go(
        self, ticks: PythonTicks | CompiledTicks, rec: Recorder, cursor: Cursor, chunk: int
    ) -> SimResult:
        """Every segment; a stop or an interrupt raises with ``.result``, the ticks done."""
        T, N, start, k0 = self.T, self.N, time.perf_counter(), 0
        try:
            for k0 in range(0, N, rec.segment_ticks):
                self._segment(ticks, rec, cursor, chunk, k0, min(N, k0 + rec.segment_ticks))
            if isinstance(ticks, CompiledTicks):  # as after the last tick of the Python loop
                rec.restore_telemetry((N - 1) - k0)
        except SimulationError as exc:
            wall = time.perf_counter() - start
            rec.keep(k0, cursor.k + 1 - k0)
            exc.result = rec.result(cursor.k + 1, T, ticks.x, self.meta, "failed", str(exc), wall)
            raise
        except KeyboardInterrupt:
            wall = time.perf_counter() - start
            done = max(k0, min(cursor.k, N))  # the ticks finished before the interrupt
            rec.keep(k0, done - k0)
            message = f"interrupted at t = {done * T:.6g} s after {done} of {N} ticks"
            err = RunInterruptedError(message)
            err.result = rec.result(done, T, ticks.x, self.meta, "failed", message, wall)
            raise err from None
        wall = time.perf_counter() - start
        if self.calls.progress is not None:
            self.calls.progress(N, N)
        return rec.result(N, T, ticks.x, self.meta, "completed", wall=wall)

    def _segment(
        self, ticks: PythonTicks | CompiledTicks, rec: Recorder, cursor: Cursor, chunk: int,
        k0: int, k1: int,
    ) -> None:  # fmt: skip
        """Ticks ``k0 .. k1 - 1``: the path and disturbances, the ticks, the rows kept."""
        t_seg = np.arange(k0, k1) * self.T
        X_d, V_d, A_d = self.trajectory.evaluate(t_seg)
        phi = total(self.disturbances, t_seg, self.plant.n)
        rec.start_segment({"X_d": X_d, "V_d": V_d, "A_d": A_d, "phi": phi})
        ticks.segment(k0, (X_d, V_d, A_d, phi))
        run_segment(ticks, cursor, self.plant, k0, X_d, self.N, self.T, chunk,
                    self.singular_value_min, self.calls)  # fmt: skip
        rec.keep(k0, k1 - k0)
        if self.on_segment is not None:
            self.on_segment(*rec.kept_rows(k0, k1), self.meta)
