"""The task signals of the plant's true state, for a run whose controller measures through a
sensor.

With ``uncertainty.sensor`` the controller sees a noisy, quantised or delayed state, and its
telemetry (``X, e, ed, edd``) is what it saw. The record keeps that under ``X_measured``,
``e_measured``, ``ed_measured`` and ``edd_measured``, and computes ``X, e, ed, edd`` from the
plant's own ``q, qd`` by the same definitions (forward kinematics, ``V = J(q) qd``, the backward
difference of V over a tick, the orientation error ``log3(R_d R^T)`` of a pose task): the
tool's true error, which the summary's ``tracking_*`` metrics, the figures, comparisons, sweeps
and the tuner use.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from voltarm.kernels.models import kernel_tree, task_kernel
from voltarm.kernels.task import task_signals

FloatArray = np.ndarray

#: The controller's telemetry that a sensor makes differ from the truth.
MEASURED = ("X", "e", "ed", "edd")


class TaskTruth:
    """Fills the true ``X, e, ed, edd`` of successive rows of a run (in order: the backward
    difference carries over from one call to the next).

    Args:
        task: The controller's task (:class:`voltarm.robot.Task`).
        sampling_period: T [s].
    """

    def __init__(self, task: Any, sampling_period: float) -> None:
        self.task = task
        self.T = float(sampling_period)
        self.tree = kernel_tree(task.robot)
        self.kernel = task_kernel(task, sampling_period) if self.tree is not None else None
        self.v_prev = np.zeros(task.m)
        self.first = True

    def fill(
        self, q: FloatArray, qd: FloatArray, X_d: FloatArray, V_d: FloatArray, A_d: FloatArray,
        out: dict[str, FloatArray],
    ) -> None:  # fmt: skip
        """Rows ``0 .. len(q) - 1`` of ``out["X"], out["e"], out["ed"], out["edd"]``."""
        X, e, ed, edd = (out[name] for name in MEASURED)
        if self.kernel is not None:
            fn: Any = task_signals
            fn(np.ascontiguousarray(q), np.ascontiguousarray(qd), np.ascontiguousarray(X_d),
               np.ascontiguousarray(V_d), np.ascontiguousarray(A_d), self.tree, self.kernel,
               self.v_prev, self.first, X, e, ed, edd)  # fmt: skip
        else:  # joints the kernels do not know: Pinocchio
            task = self.task
            for j in range(q.shape[0]):
                pos, R, J = task.kinematics(q[j])
                V = J @ qd[j]
                A = np.zeros_like(V) if (self.first and j == 0) else (V - self.v_prev) / self.T
                self.v_prev = V
                X[j] = pos
                e[j], ed[j], edd[j] = task.errors(pos, R, V, A, X_d[j], V_d[j], A_d[j])
        if q.shape[0]:
            self.first = False
