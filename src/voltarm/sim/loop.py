"""The discrete-time loop: controller at the ticks, zero-order hold, RK4 plant in between.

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
    SimulationError,
    SingularityError,
    TimingError,
)
from voltarm.kernels import loop as compiled_loop
from voltarm.kernels.rigid_body import new_workspace
from voltarm.plant import ElectricArm
from voltarm.sim.result import SimResult
from voltarm.trajectories import Trajectory
from voltarm.uncertainty import Sensor

FloatArray = np.ndarray
ProgressFn = Callable[[int, int], None]
TickFn = Callable[[int, float, FloatArray, FloatArray], None]

_RTOL = 1e-9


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
    n = round(ratio)
    if n < 1 or abs(ratio - n) > _RTOL * max(1.0, ratio):
        raise TimingError(
            f"duration {duration:g} s is not a whole number of sampling periods "
            f"({sampling_period:g} s); e.g. {max(n, 1) * sampling_period:g} s"
        )
    return int(n)


def _voltage_error(t: float) -> NonFiniteStateError:
    return NonFiniteStateError(f"the controller's voltage became non-finite at t = {t:.6g} s")


def _singularity_error(t: float, sigma: float, limit: float) -> SingularityError:
    return SingularityError(
        f"the arm came too close to a singularity at t = {t:.6g} s: smallest singular value "
        f"of the task Jacobian {sigma:.3g} < {limit:g} (monitor.singular_value_min)"
    )


def _raise_state_error(
    status: int,
    x: FloatArray,
    n: int,
    lo: FloatArray,
    hi: FloatArray,
    names: list[str],
    t: float,
    arm: ElectricArm,
) -> None:
    if status == 1:
        where = arm._describe(np.flatnonzero(~np.isfinite(x)))
        raise NonFiniteStateError(f"the plant state became non-finite at t = {t:.6g} s: {where}")
    q = x[:n]
    j = int(np.flatnonzero((q < lo - 1e-9) | (q > hi + 1e-9))[0])
    raise JointLimitError(
        f"joint {names[j]!r} left its limits at t = {t:.6g} s: "
        f"q = {q[j]:.6g}, limits [{lo[j]:g}, {hi[j]:g}]"
    )


@dataclass
class _Cursor:
    """Where a run is: the tick being computed, and the state that stopped it (if any)."""

    k: int = 0
    x: FloatArray | None = None


class _CompiledRun:
    """The ticks of one run in :func:`voltarm.kernels.loop.closed_loop`.

    Building it loads the compiled loop (from numba's cache, or compiling it on a new
    machine), so that the run's wall time is the simulation's own.
    """

    def __init__(
        self,
        arm: ElectricArm,
        kernel: compiled_loop.ControllerKernel,
        x: FloatArray,
        path: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
        state_log: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
        T: float,
        substeps: int,
        check_joint_limits: bool,
        singular_value_min: float,
    ) -> None:
        n = arm.n
        self.arm, self.kernel, self.x, self.T = arm, kernel, x, T
        self.singular_value_min = singular_value_min
        lo, hi = arm.robot.lower_limits, arm.robot.upper_limits
        tree, circuit = arm.kernel_model  # type: ignore[misc]
        self.plant = compiled_loop.PlantKernel(
            tree, circuit, np.array(arm.motors.v_max, dtype=float),
            np.array(lo, dtype=float) if check_joint_limits else np.full(n, -np.inf),
            np.array(hi, dtype=float) if check_joint_limits else np.full(n, np.inf),
            T / substeps, substeps, float(singular_value_min),
        )  # fmt: skip
        self.refs = compiled_loop.Path(*(np.ascontiguousarray(a, dtype=float) for a in path))
        self.record = compiled_loop.StateLog(*state_log)
        self.ws = new_workspace(n)
        self._ticks(0, 0)  # no tick: loads the code

    def _ticks(self, k0: int, k1: int) -> tuple[int, int]:
        return compiled_loop.closed_loop(
            k0, k1, self.x, self.refs, self.plant, self.ws, self.kernel, self.record
        )

    def run(
        self,
        cursor: _Cursor,
        progress: ProgressFn | None,
        progress_every: int,
        on_tick: TickFn | None,
        on_tick_every: int,
    ) -> FloatArray:
        """All ticks, in chunks between the callbacks; returns the final state.

        ``on_tick`` is called after every ``on_tick_every`` ticks (and after the last), for
        the last tick done, and ``progress`` every ``progress_every`` ticks. Raises the Python
        loop's errors, with ``cursor`` at the failing tick.
        """
        arm, x, T = self.arm, self.x, self.T
        n = arm.n
        N = self.refs.X_d.shape[0]
        periods = [every for every, fn in ((progress_every, progress), (on_tick_every, on_tick))
                   if fn is not None]  # fmt: skip
        k = 0
        while k < N:
            k_end = min([N] + [(k // every + 1) * every for every in periods])
            k_stop, status = self._ticks(k, k_end)
            cursor.k = k_stop
            if status == compiled_loop.NON_FINITE_VOLTAGE:
                raise _voltage_error(k_stop * T)
            if status == compiled_loop.SINGULAR:
                sigma = float(self.kernel.log.sigma_min[k_stop])
                raise _singularity_error(k_stop * T, sigma, self.singular_value_min)
            if status:
                cursor.x = x
                lo, hi = arm.robot.lower_limits, arm.robot.upper_limits
                _raise_state_error(status, x, n, lo, hi, arm.robot.joint_names,
                                   (k_stop + 1) * T, arm)  # fmt: skip
            if on_tick is not None and (k_end % on_tick_every == 0 or k_end == N):
                on_tick(k_end - 1, (k_end - 1) * T, x[:n], self.refs.X_d[k_end - 1])
            if progress is not None and k_end % progress_every == 0:
                progress(k_end, N)
            k = k_end
        return x


def simulate(
    arm: ElectricArm,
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
) -> SimResult:
    """Run the closed loop and record every signal at every tick.

    When the plant has the compiled backend, the sensor is ideal and the controller offers a
    compiled tick (:meth:`Controller.compiled_tick`, the paper's controller on position tasks),
    the ticks run in :func:`voltarm.kernels.loop.closed_loop`, in chunks between the callbacks;
    otherwise in Python. Both give the same record (the tests compare them).

    Args:
        arm: The plant.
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
        on_tick: Called as ``on_tick(k, t, q, X_d)`` every ``on_tick_every`` ticks (live view),
            with q after tick k. The compiled loop calls it after each chunk of
            ``on_tick_every`` ticks, for the chunk's last tick.
        meta: Extra metadata to store in the result.
        compiled: Use the compiled loop where it applies (False: always the Python loop).

    Returns:
        The full record.

    Raises:
        TimingError: If the timing does not fit.
        NonFiniteStateError: If the state or a voltage becomes non-finite; ``.result`` holds
            the record up to that tick.
        JointLimitError: If a joint leaves its limits; ``.result`` holds the partial record.
        SingularityError: If the arm comes too close to a singularity; likewise.
    """
    T = float(sampling_period)
    substeps = compute_substeps(T, substeps=substeps)
    N = compute_ticks(duration, T)
    n = arm.n
    x = arm.check_state(x0).copy()
    lo = arm.robot.lower_limits
    hi = arm.robot.upper_limits
    names = arm.robot.joint_names
    motors = arm.motors

    t = np.arange(N) * T
    X_d, V_d, A_d = trajectory.evaluate(t)
    phi = total(disturbances, t, n)

    controller.reset()
    if sensor is not None:
        sensor.reset()
    measure = None if sensor is None or sensor.ideal else sensor.measure
    logs: dict[str, FloatArray] = {
        "q": np.empty((N, n)),
        "qd": np.empty((N, n)),
        "I": np.empty((N, n)),
        "v_cmd": np.empty((N, n)),
        "v": np.empty((N, n)),
    }
    tel = controller.telemetry
    sigma = tel.get("sigma_min") if singular_value_min > 0 else None
    tel_logs = {name: np.empty((N, *np.shape(arr))) for name, arr in tel.items()}
    tel_pairs = [(tel_logs[name], arr) for name, arr in tel.items()]
    q_log, qd_log, i_log = logs["q"], logs["qd"], logs["I"]
    vc_log, v_log = logs["v_cmd"], logs["v"]
    advance = arm.advance
    saturate = motors.saturate
    ctrl_step = controller.step

    base_meta: dict[str, Any] = {
        "robot": arm.robot.name,
        "joint_names": names,
        "end_effector": arm.robot.end_effector,
        "controller": controller.name,
        "sampling_period": T,
        "substeps": substeps,
        "duration": float(duration),
        "ticks_planned": N,
        "v_max": motors.v_max.tolist(),
        **(meta or {}),
    }

    def record(k_done: int, status: str, message: str = "", wall: float = 0.0) -> SimResult:
        signals: dict[str, FloatArray] = {
            "X_d": X_d[:k_done],
            "V_d": V_d[:k_done],
            "A_d": A_d[:k_done],
            "phi": phi[:k_done],
        }
        signals.update({name: arr[:k_done] for name, arr in logs.items()})
        signals.update({name: arr[:k_done] for name, arr in tel_logs.items()})
        info = {**base_meta, "status": status, "ticks": k_done, "wall_time_s": wall}
        if message:
            info["error"] = message
        return SimResult(t[:k_done].copy(), signals, x.copy(), info)

    kernel = None
    if compiled and measure is None and arm.kernel_model is not None:
        kernel = controller.compiled_tick({**logs, **tel_logs})
    base_meta["loop"] = "python" if kernel is None else "compiled"
    base_meta["plant_backend"] = arm.backend
    if arm.backend_reason:
        base_meta["plant_backend_reason"] = arm.backend_reason
    cursor = _Cursor()

    compiled_run = None
    if kernel is not None:
        compiled_run = _CompiledRun(
            arm, kernel, x, (X_d, V_d, A_d, phi), (q_log, qd_log, i_log, v_log), T, substeps,
            check_joint_limits, singular_value_min,
        )  # fmt: skip

    start = time.perf_counter()
    try:
        if compiled_run is not None:
            x = compiled_run.run(cursor, progress, progress_every, on_tick, on_tick_every)
            for name, arr in tel.items():  # as after the last tick of the Python loop
                arr[...] = tel_logs[name][N - 1]
        else:
            for k in range(N):
                cursor.k = k
                q = x[:n]
                qd = x[n : 2 * n]
                q_log[k] = q
                qd_log[k] = qd
                i_log[k] = x[2 * n :]
                if measure is not None:
                    q_m, qd_m = measure(q, qd)
                    v_cmd = ctrl_step(k * T, q_m, qd_m, X_d[k], V_d[k], A_d[k])
                else:
                    v_cmd = ctrl_step(k * T, q, qd, X_d[k], V_d[k], A_d[k])
                vc_log[k] = v_cmd
                v_log[k] = saturate(v_cmd)
                for log, arr in tel_pairs:
                    log[k] = arr
                if not np.isfinite(v_cmd).all():
                    raise _voltage_error(k * T)
                if sigma is not None and sigma < singular_value_min:
                    raise _singularity_error(k * T, float(sigma), singular_value_min)
                x_new, status = advance(x, v_cmd, phi[k], T, substeps, check_joint_limits)
                if status:
                    cursor.x = x_new
                    _raise_state_error(status, x_new, n, lo, hi, names, (k + 1) * T, arm)
                x = x_new
                if on_tick is not None and k % on_tick_every == 0:
                    on_tick(k, k * T, x[:n], X_d[k])
                if progress is not None and (k + 1) % progress_every == 0:
                    progress(k + 1, N)
    except SimulationError as exc:
        wall = time.perf_counter() - start
        if cursor.x is not None:
            x = cursor.x
        exc.result = record(cursor.k + 1, "failed", str(exc), wall)
        raise
    wall = time.perf_counter() - start
    if progress is not None:
        progress(N, N)
    return record(N, "completed", wall=wall)
