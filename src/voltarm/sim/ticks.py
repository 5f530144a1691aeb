"""The tick drivers: the ticks of a segment in Python or in the compiled loop.

Both drivers take rows ``j0 .. j1 - 1`` of a segment and return ``(j1, OK)`` or the row and
:class:`~voltarm.status.Status` of the first problem: :class:`PythonTicks` (the controller's
``step``, the plant's ``advance``, any :class:`~voltarm.plants.Plant`) and
:class:`CompiledTicks` (:func:`voltarm.kernels.loop.closed_loop`). :func:`run_segment` runs a
segment through either, in chunks between the callbacks, and raises a stop's exception
(:func:`voltarm.sim.stops.stop_error`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import voltarm.compile_ahead as ahead
from voltarm.kernels import loop as compiled_loop
from voltarm.kernels.rigid_body import new_workspace
from voltarm.plants import CompiledPlant, Plant
from voltarm.sim.controller import Controller
from voltarm.sim.recorder import state_signals
from voltarm.sim.stops import stop_error
from voltarm.status import Status

FloatArray = np.ndarray
ProgressFn = Callable[[int, int], None]
TickFn = Callable[[int, float, FloatArray, FloatArray], None]

#: RK4 steps the compiled loop takes between two returns to Python (where Ctrl-C, SIGTERM and
#: the callbacks act): about 0.1 s of work on a small arm, whatever the substeps.
CHUNK_WORK = 20_000


def chunk_ticks(substeps: int) -> int:
    """Ticks per chunk: bounded by work, so that Ctrl-C and the callbacks act within a
    fraction of a second whatever the substeps."""
    return max(1, CHUNK_WORK // max(1, substeps))


@dataclass
class Cursor:
    """Where a run is: the tick being computed."""

    k: int = 0


@dataclass(frozen=True)
class Callbacks:
    """What the loop calls between the chunks (:func:`voltarm.sim.simulate`'s arguments)."""

    progress: ProgressFn | None = None
    progress_every: int = 250
    on_tick: TickFn | None = None
    on_tick_every: int = 1


class PythonTicks:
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
        cursor: Cursor,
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
        blocks = [(logs[name], (3 + k) * n) for k, name in
                  enumerate(state_signals(plant.state_blocks))]  # fmt: skip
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
            i_log[j] = x[2 * n : 3 * n]
            for log, start in blocks:
                log[j] = x[start : start + n]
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


class CompiledTicks:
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
        state_log: tuple[FloatArray, ...],
    ) -> None:
        self.x = x
        self.kernel = kernel
        self.plant = plant.compiled_plant(T, substeps, check_joint_limits, singular_value_min)
        self.ws = new_workspace(plant.n)
        self.record = compiled_loop.StateLog(*state_log)
        n = plant.n
        self.segment(0, (np.zeros((1, 3)),) * 3 + (np.zeros((1, n)),))
        _compile_ahead(self, plant)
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
        """Rows ``j0 .. j1 - 1`` of the segment, as :meth:`PythonTicks.ticks`."""
        return compiled_loop.closed_loop(
            j0, j1, self.x, self.refs, self.plant, self.ws, self.kernel, self.record
        )


def _compile_ahead(ticks: CompiledTicks, plant: CompiledPlant) -> None:
    """On a first run (:mod:`voltarm.compile_ahead`), before the closed loop is compiled: the
    plant's period and then its rows (``plant.rows_job``) compiled in a worker while the
    controller's tick is compiled here (:func:`voltarm.kernels.loop.callees`); the loop, which
    links the tick and the period, is compiled once the period is in the cache. Measured on 2
    cores (``bench/results/startup_issue19d.json``): a first run of Simulation 1 in 14.9 s
    instead of 27.4 s."""
    loop_args = (0, 0, ticks.x, ticks.refs, ticks.plant, ticks.ws, ticks.kernel, ticks.record)
    if not ahead.wanted() or not ahead.needs_compiling(compiled_loop.closed_loop, loop_args):
        return
    tick, period = compiled_loop.callees(*loop_args[2:])
    jobs = [period]
    rows = getattr(plant, "rows_job", None)  # CompiledArm's: its derivative's and psi's kernel
    if callable(rows):
        jobs.append(rows())
    if not ahead.start(jobs):
        return
    if tick is not None:
        ahead.compile_here(*tick)
    ahead.wait_for(period[0])


def run_segment(
    ticks: PythonTicks | CompiledTicks,
    cursor: Cursor,
    plant: Plant,
    k_first: int,
    X_d: FloatArray,
    N: int,
    T: float,
    chunk: int,
    singular_value_min: float,
    calls: Callbacks,
) -> None:
    """The ticks of one segment (``k_first`` onwards, of N in all), in chunks between the
    callbacks: ``on_tick`` after every ``on_tick_every`` ticks (and after the last), for the
    last tick done; ``progress`` every ``progress_every`` ticks. A stop raises its exception
    (:func:`stop_error`), with ``cursor`` at the tick."""
    n = plant.n
    progress, progress_every = calls.progress, calls.progress_every
    on_tick, on_tick_every = calls.on_tick, calls.on_tick_every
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
