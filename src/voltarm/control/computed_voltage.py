"""Baseline: model-based computed voltage.

Computed torque on the controller's nominal rigid-body and rotor model, mapped through its nominal
motor model to a voltage (exact when the model is exact):

    qdd_ref = J^+ (A_d + kd ed + kp e - Jdot qd)
    tau     = D(q) qdd_ref + C(q, qd) qd + G(q)                       (eq. 1)
    I_ref   = (J_m qdd_ref / r + B qd / r + r tau) / Km                (eqs. 2-3, 5)
    v       = R I_ref + L (I_ref - I_ref,prev) / T + Kb qd / r         (eq. 4)

(``A_d = edd + A`` as measured; ``I_ref,prev = I_ref`` at the first tick). The law's one
implementation is :func:`computed_voltage_reference` and :func:`computed_voltage_law`;
``Jdot qd`` and ``tau`` come from the kernels (:mod:`voltarm.kernels.dynamics`) in the compiled
tick :func:`computed_voltage_tick`, from Pinocchio otherwise. Position tasks only.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, PositiveFloat

from voltarm.control.base import ControllerParams, register
from voltarm.control.common import FloatArray, TaskController, TaskLog, TaskState, measure_into
from voltarm.errors import ConfigError
from voltarm.kernels.dispatch import register_tick
from voltarm.kernels.dynamics import bias_acceleration, rnea
from voltarm.kernels.jit import inner
from voltarm.kernels.task import TaskLaw, inverse_apply
from voltarm.kernels.tree import Tree


class ComputedVoltageParams(ControllerParams):
    """Task-space gains [1/s^2, 1/s] (higher than the paper's: a model-based law can afford the
    bandwidth) and the inverse's damping [m/rad]."""

    kp: PositiveFloat = 2500.0
    kd: PositiveFloat = 100.0
    damping: float = Field(default=0.0, ge=0.0)


class ComputedVoltageKernelParams(NamedTuple):
    """Gains ``kp, kd``, and the nominal motors per joint (n,) each: ``J / r``, ``B / r``,
    ``r``, ``Km``, ``R``, ``L``, ``Kb / r``."""

    law: TaskLaw
    kp: float
    kd: float
    j_r: np.ndarray
    b_r: np.ndarray
    r: np.ndarray
    km: np.ndarray
    res: np.ndarray
    ind: np.ndarray
    kb_r: np.ndarray


class ComputedVoltageState(NamedTuple):
    """The task measurement's memory, ``warm[0]`` 1.0 once ``i_prev`` holds the previous
    current reference (n,)."""

    task: TaskState
    warm: np.ndarray
    i_prev: np.ndarray


@njit(cache=True, error_model="numpy")
def computed_voltage_reference(
    k: int, J: np.ndarray, A: np.ndarray, bias: np.ndarray, prm: ComputedVoltageKernelParams,
    log: TaskLog,
) -> np.ndarray:  # fmt: skip  # pragma: no cover - compiled
    """``qdd_ref = J^+ (a_ref + kd ed + kp e - Jdot qd)`` from row k's errors and the task
    point's bias acceleration ``Jdot qd`` (3,)."""
    m = A.shape[0]
    rows = prm.law.task.rows
    e, ed, edd = log.e[k], log.ed[k], log.edd[k]
    rhs = np.empty((m, 1))
    for i in range(m):
        rhs[i, 0] = (edd[i] + A[i]) + prm.kd * ed[i] + prm.kp * e[i] - bias[rows[i]]
    return inverse_apply(J, rhs, prm.law.exact, prm.law.damping)[:, 0].copy()


@njit(cache=True, error_model="numpy")
def computed_voltage_law(
    k: int, x: np.ndarray, qdd: np.ndarray, tau: np.ndarray, prm: ComputedVoltageKernelParams,
    st: ComputedVoltageState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """From ``qdd_ref`` and ``tau = D qdd_ref + C qd + G`` of the nominal model:
    ``I_ref = (J/r qdd_ref + B/r qd + r tau) / Km``, ``v = R I_ref + L dI_ref/dt + Kb/r qd``
    (``dI_ref/dt = 0`` at the first tick)."""
    n = qdd.shape[0]
    warm = st.warm[0] > 0.5
    for i in range(n):
        w = x[n + i]
        current = (prm.j_r[i] * qdd[i] + prm.b_r[i] * w + prm.r[i] * tau[i]) / prm.km[i]
        di = (current - st.i_prev[i]) / prm.law.task.T if warm else 0.0
        st.i_prev[i] = current
        log.v_cmd[k, i] = prm.res[i] * current + prm.ind[i] * di + prm.kb_r[i] * w
    st.warm[0] = 1.0


@inner
def computed_voltage_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: ComputedVoltageKernelParams, st: ComputedVoltageState, log: TaskLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The task measurement, ``Jdot qd`` and the inverse dynamics from the kernels, then
    :func:`computed_voltage_reference` and :func:`computed_voltage_law`."""
    J, A, _ = measure_into(k, x, X_d, V_d, A_d, tree, prm.law, st.task, log)
    n = tree.parent.shape[0]
    task = prm.law.task
    q = x[:n].copy()
    qd = x[n : 2 * n].copy()
    bias = bias_acceleration(q, qd, task.frame_joint, task.frame_pos, tree)
    qdd = computed_voltage_reference(k, J, A, bias, prm, log)
    computed_voltage_law(k, x, qdd, rnea(q, qd, qdd, tree), prm, st, log)


register_tick(ComputedVoltageKernelParams, computed_voltage_tick)


@register("computed_voltage", ComputedVoltageParams)
class ComputedVoltageController(TaskController):
    """Computed torque on the nominal model, through the nominal motor model to voltages."""

    params: ComputedVoltageParams

    def _kernel(self) -> tuple[ComputedVoltageKernelParams, ComputedVoltageState]:
        if self.task.kind != "position":
            raise ConfigError("controller.type computed_voltage supports position tasks only")
        p, m = self.params, self.motors
        r = np.asarray(m.r, dtype=float)
        motor = (np.asarray(m.J) / r, np.asarray(m.B) / r, r, m.Km, m.R, m.L,
                 np.asarray(m.Kb) / r)  # fmt: skip
        prm = ComputedVoltageKernelParams(self._law(), float(p.kp), float(p.kd),
                                          *(np.array(a, dtype=float) for a in motor))  # fmt: skip
        state = ComputedVoltageState(self._task_state, np.zeros(1), np.zeros(self.n))
        return prm, state

    def reset(self) -> None:
        """Forget the previous task velocity and current reference."""
        super().reset()
        self._kernel_state.warm[0] = 0.0
        self._kernel_state.i_prev[:] = 0.0

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> None:  # fmt: skip
        robot, n, prm = self.robot, self.n, self._kernel_params
        q, qd = x[:n].copy(), x[n:].copy()
        bias = robot.task_bias_acceleration(q, qd)
        qdd = computed_voltage_reference(0, J, A, bias, prm, self._log1)
        tau = robot.mass_matrix(q) @ qdd + robot.coriolis(q, qd) + robot.gravity(q)
        computed_voltage_law(0, x, qdd, tau, prm, self._kernel_state, self._log1)
