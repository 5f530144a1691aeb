"""Pieces the baseline controllers share: the compiled tick and its record (the law of each
baseline is written once, in :mod:`voltarm.kernels.laws`, and both loops call it), the task for
the kernels, and, for joints the kernels do not know, the task errors with the
backward-difference acceleration, the (damped) inverse of the task Jacobian and the standard
telemetry of the numpy path."""

from __future__ import annotations

from abc import abstractmethod
from typing import Any

import numpy as np

from voltarm.actuators import MotorBank
from voltarm.control.base import Controller, ControllerParams
from voltarm.kernels.laws import TaskLaw, TaskLog, TaskState, tick_once
from voltarm.kernels.loop import ControllerKernel
from voltarm.kernels.models import kernel_tree, task_kernel
from voltarm.kernels.rigid_body import Tree
from voltarm.robot import Robot, Task

FloatArray = np.ndarray


class TaskErrors:
    """``e, ed, edd`` of a task at each tick, with ``A_k = (V_k - V_{k-1}) / T`` (0 at k = 0)."""

    def __init__(self, task: Task, sampling_period: float) -> None:
        self.task = task
        self.T = float(sampling_period)
        self.reset()

    def reset(self) -> None:
        """Forget the previous task velocity."""
        self._v_prev: FloatArray | None = None

    def __call__(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, a_d: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(X, J, e, ed, edd, A)``: tool position, task Jacobian, errors, and the measured task
        acceleration."""
        X, R, J = self.task.kinematics(q)
        V = J @ qd
        A = np.zeros_like(V) if self._v_prev is None else (V - self._v_prev) / self.T
        self._v_prev = V
        e, ed, edd = self.task.errors(X, R, V, A, x_d, v_d, a_d)
        return X, J, e, ed, edd, A


class TaskController(Controller):
    """Base of the task-space baselines: the task, the standard telemetry, and the law's
    compiled tick (:mod:`voltarm.kernels.laws`).

    A subclass implements :meth:`_kernel` (the law's parameters and state for the kernels),
    names its own signal in :attr:`extra` (one value per joint) and implements
    :meth:`_measured_law`, which runs the same compiled law on a measurement made with
    Pinocchio (for joints the kernels do not know, or ``compiled=False``).
    """

    #: The telemetry name of the law's own signal (the record's ``extra``), or None.
    extra: str | None = None

    def __init__(
        self, robot: Robot, motors: MotorBank, sampling_period: float, params: ControllerParams,
        task: Task | None = None, compiled: bool = True,
    ) -> None:  # fmt: skip
        super().__init__(robot, motors, sampling_period)
        self.params = params
        self.task = task if task is not None else Task(robot)
        self.errors = TaskErrors(self.task, sampling_period)
        n, m = robot.nv, self.task.m
        self.n, self.m = n, m
        self._task_kernel = task_kernel(self.task, sampling_period)
        self._task_state = TaskState(np.ones(1), np.zeros(m))
        self._kernel_params, self._kernel_state = self._kernel()
        self._tree: Tree | None = None
        if compiled and self._has_tick():
            self._tree = kernel_tree(robot)
        self._log1 = self._new_log(1)
        self.telemetry = {
            name: arr.reshape(arr.shape[1:]) for name, arr in self._named(self._log1).items()
        }
        self._x1 = np.zeros(2 * n)
        self._path1 = np.zeros((3, 1, 3))

    @property
    def compiled(self) -> bool:
        """Whether the whole tick (kinematics too) runs in the compiled kernel."""
        return self._tree is not None

    def _has_tick(self) -> bool:
        """Whether the law has a compiled tick for this task (default: any task)."""
        return True

    @abstractmethod
    def _kernel(self) -> tuple[Any, Any]:
        """The compiled law's ``(params, state)``."""

    @abstractmethod
    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray
    ) -> None:
        """The compiled law on a Pinocchio measurement (errors in row 0 of the one-row
        record), writing ``v_cmd`` (and the law's signal) into row 0."""

    def _law(self) -> TaskLaw:
        """The task and inverse of the compiled law (``jacobian_scale``, ``damping`` of the
        parameters, the exact inverse for a square Jacobian without damping)."""
        p: Any = self.params
        damping = float(p.damping)
        return TaskLaw(self._task_kernel, float(getattr(p, "jacobian_scale", 1.0)),
                       self.m == self.n and damping == 0.0, damping)  # fmt: skip

    def _new_log(self, ticks: int) -> TaskLog:
        n, m = self.n, self.m
        return TaskLog(
            np.zeros((ticks, n)), np.zeros((ticks, 3)), np.zeros((ticks, m)),
            np.zeros((ticks, m)), np.zeros((ticks, m)), np.zeros(ticks),
            np.zeros((ticks, n if self.extra else 0)),
        )  # fmt: skip

    def _named(self, log: TaskLog) -> dict[str, np.ndarray]:
        """The record's arrays under their telemetry names (without ``v_cmd``)."""
        out = {name: getattr(log, name) for name in ("X", "e", "ed", "edd", "sigma_min")}
        if self.extra:
            out[self.extra] = log.extra
        return out

    def reset(self) -> None:
        """Forget the previous task velocity."""
        self.errors.reset()
        self._task_state.flags[0] = 1.0
        self._task_state.v_prev[:] = 0.0
        self._task_kernel.R_desired[:] = self.task.R_desired

    def compiled_tick(self, record: dict[str, np.ndarray]) -> ControllerKernel | None:
        """The compiled tick, writing into the run's record (``v_cmd`` and the telemetry)."""
        if self._tree is None:
            return None
        N = record["v_cmd"].shape[0]
        extra = record[self.extra] if self.extra else np.zeros((N, 0))
        log = TaskLog(record["v_cmd"], record["X"], record["e"], record["ed"], record["edd"],
                      record["sigma_min"], extra)  # fmt: skip
        return ControllerKernel(self._tree, self._kernel_params, self._kernel_state, log,
                                None)  # fmt: skip

    def step(
        self, t: float, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """The compiled tick at row 0 of a one-row record, or the Pinocchio measurement and
        :meth:`_measured_law`."""
        n = self.n
        x, log = self._x1, self._log1
        x[:n] = q
        x[n:] = qd
        if self._tree is not None:
            path = self._path1
            path[0, 0] = x_d
            path[1, 0] = v_d
            path[2, 0] = a_d
            fn: Any = tick_once
            fn(x, path, self._tree, self._kernel_params, self._kernel_state, log)
            return log.v_cmd[0].copy()
        X, J, e, ed, edd, A = self.errors(q, qd, x_d, v_d, a_d)
        log.X[0], log.e[0], log.ed[0], log.edd[0] = X, e, ed, edd
        log.sigma_min[0] = np.linalg.svd(J, compute_uv=False)[-1]
        self._measured_law(x, np.ascontiguousarray(J), A, x_d, v_d)
        return log.v_cmd[0].copy()
