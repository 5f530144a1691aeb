"""The discrete-time loop: controller at the ticks, zero-order hold, RK4 plant in between.

One driver (:func:`simulate`) runs any :class:`~voltarm.plants.Plant` with any controller: the
ticks go in chunks either through Python (:class:`_PythonTicks`: the controller's ``step``, the
plant's ``advance``) or through the compiled loop (:class:`_CompiledTicks`,
:func:`voltarm.kernels.loop.closed_loop`); both return at the first problem with a
:class:`~voltarm.status.Status`, and the driver alone calls back, reports progress and turns a
status into its exception (:func:`stop_error`).

Time is counted in integer ticks ``k``; the tick time is ``t_k = k T``, never a running sum. The
first controller update happens at ``t = 0`` with the initial state (as Drake's periodic discrete
updates do). Over ``[t_k, t_{k+1})`` the applied voltage and the disturbance are held constant and
the plant is integrated with ``substeps`` RK4 steps of ``T / substeps`` (dm_control's
``compute_n_steps``: the plant step must divide the sampling period).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.control import Controller
from voltarm.disturbances import Disturbance, total
from voltarm.errors import (
    JointLimitError,
    NonFiniteStateError,
    RunInterruptedError,
    SimulationError,
    SingularityError,
    TimingError,
)
from voltarm.kernels import loop as compiled_loop
from voltarm.kernels.rigid_body import new_workspace
from voltarm.plants import CompiledPlant, Plant
from voltarm.sim.result import SimResult
from voltarm.sim.truth import MEASURED, TaskTruth
from voltarm.status import Status
from voltarm.trajectories import Trajectory
from voltarm.uncertainty import Sensor

FloatArray = np.ndarray
ProgressFn = Callable[[int, int], None]
TickFn = Callable[[int, float, FloatArray, FloatArray], None]
#: ``on_segment(first_row, rows, meta)``: a segment's rows of the record, kept (streaming).
SegmentFn = Callable[[int, dict[str, FloatArray], dict[str, Any]], None]

_RTOL = 1e-9

#: The most controller ticks a run may have (about 14 h at 1 ms): a larger count is refused
#: before anything is allocated.
MAX_TICKS = 50_000_000
#: The most RK4 steps a run may take in all.
MAX_PLANT_STEPS = 2_000_000_000
#: RK4 steps the compiled loop takes between two returns to Python (where Ctrl-C, SIGTERM and
#: the callbacks act): about 0.1 s of work on a small arm, whatever the substeps.
CHUNK_WORK = 20_000


def compute_substeps(
    sampling_period: float, plant_step: float | None = None, substeps: int | None = None
) -> int:
    """Number of plant steps per sampling period.

    Args:
        sampling_period: T [s], > 0.
        plant_step: Plant integration step [s]; must divide T.
        substeps: Or directly the number of steps per period (>= 1).

    Returns:
        The number of substeps.

    Raises:
        TimingError: If T is not positive, both or neither of ``plant_step`` and ``substeps``
            are given, or the plant step does not divide T.
    """
    if not np.isfinite(sampling_period) or sampling_period <= 0:
        raise TimingError(f"sampling period must be > 0 [s], got {sampling_period}")
    if (plant_step is None) == (substeps is None):
        raise TimingError("give exactly one of the plant step [s] and the number of substeps")
    if substeps is not None:
        if int(substeps) != substeps or substeps < 1:
            raise TimingError(f"substeps must be a whole number >= 1, got {substeps}")
        return int(substeps)
    assert plant_step is not None
    if not plant_step > 0:
        raise TimingError(f"plant step must be > 0 [s], got {plant_step}")
    ratio = sampling_period / plant_step
    if not np.isfinite(ratio) or ratio > MAX_PLANT_STEPS:
        raise TimingError(
            f"the plant step {plant_step:g} s is {ratio:.3g} steps per sampling period "
            f"({sampling_period:g} s): too many"
        )
    n = round(ratio)
    if n < 1 or abs(ratio - n) > _RTOL * max(1.0, ratio):
        lower = sampling_period / max(1, int(np.floor(ratio)))
        upper = sampling_period / (int(np.floor(ratio)) + 1)
        raise TimingError(
            f"the plant step {plant_step:g} s does not divide the sampling period "
            f"{sampling_period:g} s (ratio {ratio:.6g}); valid steps are T / n, e.g. "
            f"{lower:g} s or {upper:g} s"
        )
    return int(n)


def compute_ticks(duration: float, sampling_period: float) -> int:
    """Number of controller ticks in ``duration``.

    Raises:
        TimingError: If the duration is not a positive whole multiple of T.
    """
    if not np.isfinite(duration) or duration <= 0:
        raise TimingError(f"duration must be > 0 [s], got {duration}")
    ratio = duration / sampling_period
    if not np.isfinite(ratio) or ratio > MAX_TICKS:
        raise TimingError(
            f"duration {duration:g} s at a sampling period of {sampling_period:g} s is "
            f"{ratio:.3g} ticks, more than the {MAX_TICKS:.3g} a run may have; use a longer "
            "sampling period or a shorter duration"
        )
    n = round(ratio)
    if n < 1 or abs(ratio - n) > _RTOL * max(1.0, ratio):
        raise TimingError(
            f"duration {duration:g} s is not a whole number of sampling periods "
            f"({sampling_period:g} s); e.g. {max(n, 1) * sampling_period:g} s"
        )
    return int(n)


def stop_error(
    status: int,
    k: int,
    T: float,
    plant: Plant,
    x: FloatArray,
    sigma: float = float("nan"),
    singular_value_min: float = 0.0,
) -> SimulationError:
    """The exception of a run that stopped at tick k with ``status`` (the one translation of a
    :class:`~voltarm.status.Status`, for both loops).

    Args:
        status: Not ``OK``.
        k: The tick that stopped. The controller's stops happen at ``t_k = k T``, the plant's
            at the end of the period, ``t_{k+1}``.
        T: Sampling period [s].
        plant: The plant, which names the state entries and the joint limits.
        x: The state: the offending one after a plant stop.
        sigma: The task Jacobian's smallest singular value at tick k (``SINGULAR``).
        singular_value_min: The monitor's limit (``SINGULAR``).
    """
    if status == Status.NON_FINITE_VOLTAGE:
        return NonFiniteStateError(
            f"the controller's voltage became non-finite at t = {k * T:.6g} s"
        )
    if status == Status.SINGULAR:
        return SingularityError(
            f"the arm came too close to a singularity at t = {k * T:.6g} s: smallest singular "
            f"value of the task Jacobian {sigma:.3g} < {singular_value_min:g} "
            "(monitor.singular_value_min)"
        )
    t = (k + 1) * T
    if status == Status.NON_FINITE_STATE:
        where = plant.describe_state(np.flatnonzero(~np.isfinite(x)))
        return NonFiniteStateError(f"the plant state became non-finite at t = {t:.6g} s: {where}")
    if status == Status.JOINT_LIMIT:
        q = x[: plant.n]
        j = plant.limit_violation(q)
        assert j is not None, "JOINT_LIMIT without a joint outside its limits"
        lo, hi = plant.joint_limits(j)
        name = plant.description.joint_names[j]
        return JointLimitError(
            f"joint {name!r} left its limits at t = {t:.6g} s: "
            f"q = {q[j]:.6g}, limits [{lo:g}, {hi:g}]"
        )
    return SimulationError(f"the run stopped at t = {k * T:.6g} s with status {status}")


@dataclass
class _Cursor:
    """Where a run is: the tick being computed."""

    k: int = 0


class _PythonTicks:
    """Ticks in Python: record, the controller's ``step``, the checks, ``plant.advance``."""

    def __init__(
        self,
        plant: Plant,
        controller: Controller,
        measure: Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray]] | None,
        x: FloatArray,
        T: float,
        substeps: int,
        check_joint_limits: bool,
        singular_value_min: float,
        logs: dict[str, FloatArray],
        tel_pairs: list[tuple[FloatArray, FloatArray]],
        cursor: _Cursor,
    ) -> None:
        self.plant, self.measure, self.x, self.T = plant, measure, x, T
        self.substeps, self.check_joint_limits = substeps, check_joint_limits
        self.singular_value_min = singular_value_min
        self.logs, self.tel_pairs, self.cursor = logs, tel_pairs, cursor
        self.ctrl_step = controller.step
        self.sigma_now = controller.telemetry.get("sigma_min") if singular_value_min > 0 else None
        self.k_first = 0

    def segment(
        self, k_first: int, path: tuple[FloatArray, FloatArray, FloatArray, FloatArray]
    ) -> None:
        """The segment starting at tick ``k_first``: desired path and disturbance, per row."""
        self.k_first = k_first
        self.X_d, self.V_d, self.A_d, self.phi = path

    def sigma(self, j: int) -> float:
        """The smallest singular value at the stopped tick."""
        return float("nan") if self.sigma_now is None else float(self.sigma_now)

    def ticks(self, j0: int, j1: int) -> tuple[int, int]:
        """Rows ``j0 .. j1 - 1`` of the segment: ``(j1, OK)`` or the row and status of a stop
        (``self.x``: the state, the offending one after a plant stop)."""
        plant, measure, T, n = self.plant, self.measure, self.T, self.plant.n
        logs = self.logs
        q_log, qd_log, i_log, vc_log, v_log = (logs[k] for k in ("q", "qd", "I", "v_cmd", "v"))
        X_d, V_d, A_d, phi = self.X_d, self.V_d, self.A_d, self.phi
        advance, amplifier, ctrl_step = plant.advance, plant.amplifier, self.ctrl_step
        sigma, sigma_min = self.sigma_now, self.singular_value_min
        substeps, check = self.substeps, self.check_joint_limits
        x = self.x
        for j in range(j0, j1):
            k = self.k_first + j
            self.cursor.k = k
            q = x[:n]
            qd = x[n : 2 * n]
            q_log[j] = q
            qd_log[j] = qd
            i_log[j] = x[2 * n :]
            if measure is not None:
                q_m, qd_m = measure(q, qd)
                v_cmd = ctrl_step(k * T, q_m, qd_m, X_d[j], V_d[j], A_d[j])
            else:
                v_cmd = ctrl_step(k * T, q, qd, X_d[j], V_d[j], A_d[j])
            vc_log[j] = v_cmd
            v_log[j] = amplifier(v_cmd)
            for log, arr in self.tel_pairs:
                log[j] = arr
            if not np.isfinite(v_cmd).all():
                self.x = x
                return j, Status.NON_FINITE_VOLTAGE
            if sigma is not None and sigma < sigma_min:
                self.x = x
                return j, Status.SINGULAR
            x, status = advance(x, v_cmd, phi[j], T, substeps, check)
            if status:
                self.x = x
                return j, status
        self.x = x
        return j1, Status.OK


class _CompiledTicks:
    """Ticks in :func:`voltarm.kernels.loop.closed_loop`, the state advanced in place.

    Building it loads the compiled loop (from numba's cache, or compiling it on a new
    machine), so that the run's wall time is the simulation's own.
    """

    def __init__(
        self,
        plant: CompiledPlant,
        kernel: compiled_loop.ControllerKernel,
        x: FloatArray,
        T: float,
        substeps: int,
        check_joint_limits: bool,
        singular_value_min: float,
        state_log: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    ) -> None:
        self.x = x
        self.kernel = kernel
        self.plant = plant.compiled_plant(T, substeps, check_joint_limits, singular_value_min)
        self.ws = new_workspace(plant.n)
        self.record = compiled_loop.StateLog(*state_log)
        n = plant.n
        self.segment(0, (np.zeros((1, 3)),) * 3 + (np.zeros((1, n)),))
        self.ticks(0, 0)  # no tick: loads the compiled code

    def segment(
        self, k_first: int, path: tuple[FloatArray, FloatArray, FloatArray, FloatArray]
    ) -> None:
        """The segment's desired path and disturbance (its rows are ticks ``k_first + j``)."""
        self.refs = compiled_loop.Reference(*(np.ascontiguousarray(a, dtype=float) for a in path))

    def sigma(self, j: int) -> float:
        """The smallest singular value at the stopped row."""
        return float(self.kernel.log.sigma_min[j])

    def ticks(self, j0: int, j1: int) -> tuple[int, int]:
        """Rows ``j0 .. j1 - 1`` of the segment, as :meth:`_PythonTicks.ticks`."""
        return compiled_loop.closed_loop(
            j0, j1, self.x, self.refs, self.plant, self.ws, self.kernel, self.record
        )


def _run_segment(
    ticks: _PythonTicks | _CompiledTicks,
    cursor: _Cursor,
    plant: Plant,
    k_first: int,
    X_d: FloatArray,
    N: int,
    T: float,
    chunk: int,
    singular_value_min: float,
    progress: ProgressFn | None,
    progress_every: int,
    on_tick: TickFn | None,
    on_tick_every: int,
) -> None:
    """The ticks of one segment (``k_first`` onwards, of N in all), in chunks between the
    callbacks: ``on_tick`` after every ``on_tick_every`` ticks (and after the last), for the
    last tick done; ``progress`` every ``progress_every`` ticks. A stop raises its exception
    (:func:`stop_error`), with ``cursor`` at the tick."""
    n = plant.n
    periods = [every for every, fn in ((progress_every, progress), (on_tick_every, on_tick))
               if fn is not None]  # fmt: skip
    k = k_first  # absolute ticks; the segment's rows are k - k_first
    k_last = k_first + X_d.shape[0]
    while k < k_last:
        k_end = min([k_last, k + chunk] + [(k // every + 1) * every for every in periods])
        cursor.k = k
        j_stop, status = ticks.ticks(k - k_first, k_end - k_first)
        k_stop = k_first + j_stop
        cursor.k = k_stop
        if status != Status.OK:
            raise stop_error(status, k_stop, T, plant, ticks.x, ticks.sigma(j_stop),
                             singular_value_min)  # fmt: skip
        if on_tick is not None and (k_end % on_tick_every == 0 or k_end == N):
            on_tick(k_end - 1, (k_end - 1) * T, ticks.x[:n], X_d[k_end - 1 - k_first])
        if progress is not None and k_end % progress_every == 0:
            progress(k_end, N)
        k = k_end


#: Ticks simulated per segment: the per-tick work arrays hold one segment, the record keeps
#: every ``record_every``-th tick of each, so memory is bounded whatever the duration.
SEGMENT_TICKS = 50_000


def record_row_bytes(n: int, telemetry: dict[str, FloatArray]) -> int:
    """Bytes of one recorded row: t, X_d, V_d, A_d, phi, q, qd, I, v_cmd, v and the
    controller's telemetry."""
    floats = 1 + 9 + 6 * n + sum(int(np.size(a)) for a in telemetry.values())
    return 8 * floats


def simulate(
    plant: Plant,
    controller: Controller,
    trajectory: Trajectory,
    disturbances: Sequence[Disturbance] = (),
    *,
    duration: float,
    sampling_period: float,
    substeps: int = 4,
    x0: FloatArray,
    check_joint_limits: bool = True,
    singular_value_min: float = 0.0,
    sensor: Sensor | None = None,
    progress: ProgressFn | None = None,
    progress_every: int = 250,
    on_tick: TickFn | None = None,
    on_tick_every: int = 1,
    meta: dict[str, Any] | None = None,
    compiled: bool = True,
    record_every: int = 1,
    segment_ticks: int = SEGMENT_TICKS,
    on_segment: SegmentFn | None = None,
) -> SimResult:
    """Run the closed loop and record every signal at every tick.

    When the plant is a :class:`~voltarm.plants.CompiledPlant` and the controller offers a
    compiled tick (:meth:`Controller.compiled_tick`; the sensor, ideal or not, is compiled in
    :mod:`voltarm.kernels.sensor`), the ticks run in
    :func:`voltarm.kernels.loop.closed_loop`; otherwise in Python. Either way they run in chunks
    between the callbacks, and both give the same record (the tests compare them).

    Args:
        plant: The plant (any :class:`~voltarm.plants.Plant`).
        controller: The voltage controller (reset before the run).
        trajectory: The desired task path.
        disturbances: Disturbance voltages added in the armature circuits.
        duration: Simulated time [s], a whole number of sampling periods.
        sampling_period: T [s].
        substeps: RK4 steps per period.
        x0: Initial state ``[q, qd, I]``.
        check_joint_limits: Stop when a joint leaves its position limits.
        sensor: What the controller measures of ``q, qd`` (noise, quantisation, delay); the
            record keeps the true state.
        singular_value_min: Stop when the controller's ``sigma_min`` telemetry (the smallest
            singular value of its task Jacobian) falls below this [m/rad].
        progress: Called as ``progress(ticks_done, ticks_total)`` every ``progress_every`` ticks.
        on_tick: Called as ``on_tick(k, t, q, X_d)`` after each chunk of ``on_tick_every``
            ticks (live view), for the chunk's last tick k, with q after tick k.
        meta: Extra metadata to store in the result.
        compiled: Use the compiled loop where it applies (False: always the Python loop).
        record_every: Keep every this many-th tick in the record (1: every tick).
        segment_ticks: Ticks simulated per segment (the per-tick work arrays hold one
            segment, so memory is the record's plus one segment's, whatever the duration).
        on_segment: Called as ``on_segment(first_row, rows, meta)`` after each segment's rows
            are kept: ``rows`` maps every signal to its record rows ``first_row ..`` (views of
            the record), ``meta`` is the run's metadata (streaming to disk,
            :mod:`voltarm.sim.stream`).

    Returns:
        The full record.

    Raises:
        TimingError: If the timing does not fit.
        NonFiniteStateError: If the state or a voltage becomes non-finite; ``.result`` holds
            the record up to that tick.
        JointLimitError: If a joint leaves its limits; ``.result`` holds the partial record.
        SingularityError: If the arm comes too close to a singularity; likewise.
        RunInterruptedError: On Ctrl-C (or SIGTERM turned into it); ``.result`` holds the ticks
            finished.
    """
    T = float(sampling_period)
    substeps = compute_substeps(T, substeps=substeps)
    N = compute_ticks(duration, T)
    n = plant.n
    x = plant.check_state(x0).copy()

    r = max(1, int(record_every))
    M = -(-N // r)  # recorded rows: ticks 0, r, 2r, ...
    S = max(1, min(N, int(segment_ticks)))

    controller.reset()
    if sensor is not None:
        sensor.reset()
    measure = None if sensor is None or sensor.ideal else sensor.measure
    names_plant = ("q", "qd", "I", "v_cmd", "v")
    logs: dict[str, FloatArray] = {name: np.empty((S, n)) for name in names_plant}
    tel = controller.telemetry
    tel_logs = {name: np.empty((S, *np.shape(arr))) for name, arr in tel.items()}
    tel_pairs = [(tel_logs[name], arr) for name, arr in tel.items()]
    # the record: every r-th tick of every segment
    kept: dict[str, FloatArray] = {
        "X_d": np.empty((M, 3)), "V_d": np.empty((M, 3)), "A_d": np.empty((M, 3)),
        "phi": np.empty((M, n)),
        **{name: np.empty((M, n)) for name in names_plant},
        **{name: np.empty((M, *np.shape(arr))) for name, arr in tel.items()},
    }  # fmt: skip
    seg: dict[str, FloatArray] = {**logs, **tel_logs}

    kernel = None
    if compiled and isinstance(plant, CompiledPlant):
        kernel = compiled_loop.with_sensor(controller.compiled_tick(seg), sensor)
    # a sensor between plant and controller: the controller's view is kept as *_measured and
    # the record's X, e, ed, edd are the plant's own (voltarm.sim.truth)
    truth = None
    task = getattr(controller, "task", None)
    if measure is not None and task is not None and all(k in tel for k in MEASURED):
        truth = TaskTruth(task, T)
        for name in MEASURED:
            kept[f"{name}_measured"] = kept.pop(name)
            seg[f"{name}_measured"] = seg.pop(name)
            seg[name] = np.empty_like(tel_logs[name])
            kept[name] = np.empty_like(kept[f"{name}_measured"])

    base_meta: dict[str, Any] = {
        **plant.description.meta(),
        "controller": controller.name,
        "sampling_period": T,
        "substeps": substeps,
        "duration": float(duration),
        "ticks_planned": N,
        "record_every": r,
        **(meta or {}),
    }

    def keep(k0: int, j_done: int) -> None:
        """Copy rows 0 .. j_done - 1 of the segment that starts at tick k0 into the record."""
        if truth is not None and j_done > 0:
            truth.fill(logs["q"][:j_done], logs["qd"][:j_done], seg["X_d"][:j_done],
                       seg["V_d"][:j_done], seg["A_d"][:j_done],
                       {name: seg[name][:j_done] for name in MEASURED})  # fmt: skip
        rows = np.arange((-k0) % r, j_done, r)
        if rows.size == 0:
            return
        dest = (k0 + rows) // r
        for name, arr in seg.items():
            kept[name][dest] = arr[rows]

    def record(k_done: int, status: str, message: str = "", wall: float = 0.0) -> SimResult:
        m = -(-k_done // r)
        signals: dict[str, FloatArray] = {name: arr[:m] for name, arr in kept.items()}
        info = {**base_meta, "status": status, "ticks": k_done, "wall_time_s": wall}
        if message:
            info["error"] = message
        return SimResult(np.arange(0, k_done, r)[:m] * T, signals, ticks.x.copy(), info)

    base_meta["loop"] = "python" if kernel is None else "compiled"
    description = plant.description.meta()
    base_meta["plant_backend"] = description["plant_backend"]
    if "plant_backend_reason" in description:
        base_meta["plant_backend_reason"] = description["plant_backend_reason"]
    cursor = _Cursor()

    ticks: _PythonTicks | _CompiledTicks
    if kernel is not None:
        assert isinstance(plant, CompiledPlant)
        ticks = _CompiledTicks(plant, kernel, x, T, substeps, check_joint_limits,
                               singular_value_min,
                               (logs["q"], logs["qd"], logs["I"], logs["v"]))  # fmt: skip
    else:
        ticks = _PythonTicks(plant, controller, measure, x, T, substeps, check_joint_limits,
                             singular_value_min, logs, tel_pairs, cursor)  # fmt: skip
    #: Ticks per chunk: bounded by work, so that Ctrl-C and the callbacks act within a
    #: fraction of a second whatever the substeps.
    chunk = max(1, CHUNK_WORK // max(1, substeps))

    start = time.perf_counter()
    k0 = 0
    try:
        for k0 in range(0, N, S):
            k1 = min(N, k0 + S)
            t_seg = np.arange(k0, k1) * T
            X_d, V_d, A_d = trajectory.evaluate(t_seg)
            phi = total(disturbances, t_seg, n)
            for name, arr in (("X_d", X_d), ("V_d", V_d), ("A_d", A_d), ("phi", phi)):
                seg[name] = arr
            ticks.segment(k0, (X_d, V_d, A_d, phi))
            _run_segment(ticks, cursor, plant, k0, X_d, N, T, chunk, singular_value_min,
                         progress, progress_every, on_tick, on_tick_every)  # fmt: skip
            keep(k0, k1 - k0)
            if on_segment is not None:
                lo, hi = -(-k0 // r), -(-k1 // r)
                on_segment(lo, {name: arr[lo:hi] for name, arr in kept.items()}, base_meta)
        if kernel is not None:
            for name, arr in tel.items():  # as after the last tick of the Python loop
                arr[...] = tel_logs[name][(N - 1) - k0]
    except SimulationError as exc:
        wall = time.perf_counter() - start
        keep(k0, cursor.k + 1 - k0)
        exc.result = record(cursor.k + 1, "failed", str(exc), wall)
        raise
    except KeyboardInterrupt:
        wall = time.perf_counter() - start
        done = max(k0, min(cursor.k, N))  # the ticks finished before the interrupt
        keep(k0, done - k0)
        message = f"interrupted at t = {done * T:.6g} s after {done} of {N} ticks"
        err = RunInterruptedError(message)
        err.result = record(done, "failed", message, wall)
        raise err from None
    wall = time.perf_counter() - start
    if progress is not None:
        progress(N, N)
    return record(N, "completed", wall=wall)
