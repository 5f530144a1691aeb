"""The closed loop of any compiled controller on the compiled plant, in one numba call.

:func:`voltarm.sim.simulate` uses it when the plant has the compiled backend and the controller
offers a compiled tick (:meth:`voltarm.control.Controller.compiled_tick`). It does at each tick
exactly what the Python loop does (record the state, measure it through the sensor, tick the
controller, check the voltage and the Jacobian, clip, RK4, check the state), writing into the
run's preallocated record, and stops at the first problem with a status code that the Python
side turns into the same exception as the Python loop. The tests compare the two loops.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

from voltarm.kernels.amplifier import amplifier_into
from voltarm.kernels.dispatch import TICKS, controller_tick
from voltarm.kernels.plant import Drive, advance_period_into, extra_blocks
from voltarm.kernels.rigid_body import Workspace
from voltarm.kernels.sensor import SensorKernel, measured
from voltarm.kernels.tree import Tree
from voltarm.status import Status

# The status codes the loop returns (voltarm.status), as plain integers: numba freezes them at
# compile time.
_OK = int(Status.OK)
_NON_FINITE_VOLTAGE = int(Status.NON_FINITE_VOLTAGE)
_SINGULAR = int(Status.SINGULAR)


class ControllerKernel(NamedTuple):
    """A compiled controller: its kinematic model, parameters, state, record and sensor.

    The type of ``params`` picks the law (:func:`voltarm.kernels.dispatch.controller_tick`); the
    record has at least ``v_cmd`` (N, n) and ``sigma_min`` (N,). ``sensor`` None: the ideal
    sensor (the loop is then compiled without the sensor's code).
    """

    tree: Tree
    params: Any
    state: Any
    log: Any
    sensor: SensorKernel | None


class PlantKernel(NamedTuple):
    """The plant and its checks for one run.

    Attributes:
        tree, circuit: The plant's model (:attr:`voltarm.plants.CompiledArm.kernel_model`).
        v_max: Amplifier limits [V], (n,).
        lower, upper: Joint limits checked after every period (``∓inf`` when not checked).
        h: RK4 step [s]. substeps: RK4 steps per period.
        sigma_limit: Stop when ``sigma_min`` falls below this (0: never).
    """

    tree: Tree
    circuit: Drive
    v_max: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    h: float
    substeps: int
    sigma_limit: float


class Reference(NamedTuple):
    """What the loop is given per tick: the desired task position, velocity and acceleration
    (N, 3) and the disturbance voltage (N, n)."""

    X_d: np.ndarray
    V_d: np.ndarray
    A_d: np.ndarray
    phi: np.ndarray


class StateLog(NamedTuple):
    """The plant side of the record, (N, n) each: ``q, qd, I`` at the tick, the voltage ``v``
    the amplifier applied over the period, the winding and housing temperatures and the
    bristle deflection (each written when the state has it; else any array)."""

    q: np.ndarray
    qd: np.ndarray
    current: np.ndarray
    v: np.ndarray
    temperature: np.ndarray
    housing: np.ndarray
    bristle: np.ndarray


@njit(cache=True, error_model="numpy")
def closed_loop(
    k0: int,
    k1: int,
    x: np.ndarray,
    path: Reference,
    plant: PlantKernel,
    ws: Workspace,
    ctrl: ControllerKernel,
    record: StateLog,
) -> tuple[int, int]:  # pragma: no cover - compiled
    """Ticks ``k0 .. k1 - 1``; x is advanced in place.

    Returns:
        ``(k, status)``: the tick reached (``k1`` when all went well) and a
        :class:`voltarm.status.Status` code: ``OK``, or the problem at tick k. After a plant
        problem x is the offending state.
    """
    n = plant.v_max.shape[0]
    log = ctrl.log
    thermal, hoff, zoff = extra_blocks(x, n, plant.circuit)
    for k in range(k0, k1):
        for i in range(n):
            record.q[k, i] = x[i]
            record.qd[k, i] = x[n + i]
            record.current[k, i] = x[2 * n + i]
        if thermal:
            for i in range(n):
                record.temperature[k, i] = x[3 * n + i]
        if hoff >= 0:
            for i in range(n):
                record.housing[k, i] = x[hoff + i]
        if zoff >= 0:
            for i in range(n):
                record.bristle[k, i] = x[zoff + i]
        xm = measured(x, n, ctrl.sensor)
        controller_tick(k, xm, path.X_d, path.V_d, path.A_d, ctrl.tree, ctrl.params,
                        ctrl.state, log)  # fmt: skip
        applied = record.v[k]
        if not amplifier_into(log.v_cmd[k], plant.v_max, applied):
            return k, _NON_FINITE_VOLTAGE
        if log.sigma_min[k] < plant.sigma_limit:
            return k, _SINGULAR
        status = advance_period_into(
            x, applied, path.phi[k], plant.lower, plant.upper, plant.h, plant.substeps,
            plant.tree, plant.circuit, ws,
        )  # fmt: skip
        if status != _OK:
            return k, status
    return k1, _OK


def callees(
    x: np.ndarray, path: Reference, plant: PlantKernel, ws: Workspace, ctrl: ControllerKernel,
    record: StateLog,
) -> tuple[tuple[Any, tuple[Any, ...]] | None, tuple[Any, tuple[Any, ...]]]:  # fmt: skip
    """The two kernels :func:`closed_loop` links, each with arguments of the types it calls
    them with: the controller's tick (None when its type has none registered) and the plant's
    period :func:`~voltarm.kernels.plant.advance_period_into`. For compiling them before the
    loop, apart (:mod:`voltarm.compile_ahead`); kept beside the loop's calls."""
    tick = TICKS.get(type(ctrl.params))
    measured_x = x if ctrl.sensor is None else ctrl.sensor.out  # what measured() returns
    tick_job = None if tick is None else (tick, (
        0, measured_x, path.X_d, path.V_d, path.A_d, ctrl.tree, ctrl.params, ctrl.state,
        ctrl.log,
    ))  # fmt: skip
    period = (x, record.v[0], path.phi[0], plant.lower, plant.upper, plant.h, plant.substeps,
              plant.tree, plant.circuit, ws)  # fmt: skip
    return tick_job, (advance_period_into, period)


def with_sensor(kernel: ControllerKernel | None, sensor: Any) -> ControllerKernel | None:
    """The compiled controller measuring through ``sensor`` (a
    :class:`voltarm.uncertainty.Sensor`, or None: ideal)."""
    if kernel is None or sensor is None or sensor.ideal:
        return kernel
    return kernel._replace(sensor=sensor.kernel)
