"""Numpy evaluations of each controller's law as its module docstring writes it, for the tests
only: the controllers themselves run the one compiled implementation of each law
(:mod:`voltarm.kernels.laws`, :mod:`voltarm.kernels.fuzzy`). Each reference subclasses its
controller for the parameters and the telemetry, measures the task with Pinocchio
(:class:`voltarm.control.common.TaskErrors`, :meth:`voltarm.robot.Task.kinematics`) and evaluates
the equations with numpy and LAPACK."""

from __future__ import annotations

from typing import Any

import numpy as np

from voltarm.control import (
    ComputedVoltageController,
    FuzzyTaskSpaceController,
    JointPIDController,
    SlidingModeController,
    TaskPDController,
)
from voltarm.control.base import Controller
from voltarm.robot import damped_solve

FloatArray = np.ndarray


def inverse(J: FloatArray, rhs: FloatArray, damping: float) -> FloatArray:
    """``J^-1 rhs`` for a square J without damping, else the damped least-squares ``J^+ rhs``."""
    if J.shape[0] == J.shape[1] and damping == 0.0:
        return np.linalg.solve(J, rhs)
    return damped_solve(J, rhs, damping)


class _Baseline:
    """Measure, publish the standard telemetry, evaluate :meth:`numpy_law`."""

    telemetry: dict[str, FloatArray]
    errors: Any

    def step(self, t: float, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
             a_d: FloatArray) -> FloatArray:  # fmt: skip
        X, J, e, ed, edd, A = self.errors(q, qd, x_d, v_d, a_d)
        tel = self.telemetry
        tel["X"][:] = X
        tel["e"][:] = e
        tel["ed"][:] = ed
        tel["edd"][:] = edd
        tel["sigma_min"][...] = np.linalg.svd(J, compute_uv=False)[-1]
        return self.numpy_law(q, qd, x_d, v_d, J, e, ed, edd + A)

    def numpy_law(self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
                  J: FloatArray, e: FloatArray, ed: FloatArray,
                  a_ref: FloatArray) -> FloatArray:  # fmt: skip
        raise NotImplementedError


class TaskPDReference(_Baseline, TaskPDController):
    """``v = Jh^-1 (a_ref + kd ed + kp e)``."""

    def numpy_law(self, q, qd, x_d, v_d, J, e, ed, a_ref):  # type: ignore[no-untyped-def]
        p = self.params
        return inverse(p.jacobian_scale * J, a_ref + p.kd * ed + p.kp * e, p.damping)


class SlidingModeReference(_Baseline, SlidingModeController):
    """``v = Jh^-1 (a_ref + lam ed) + K sat(Jh^-1 (ed + lam e) / phi)``."""

    def numpy_law(self, q, qd, x_d, v_d, J, e, ed, a_ref):  # type: ignore[no-untyped-def]
        p = self.params
        rhs = np.stack([a_ref + p.lam * ed, ed + p.lam * e], axis=1)
        sol = inverse(p.jacobian_scale * J, rhs, p.damping)
        s = sol[:, 1]
        self.telemetry["s"][:] = s
        switch = np.sign(s) if p.boundary == 0.0 else np.clip(s / p.boundary, -1.0, 1.0)
        return sol[:, 0] + p.bound * switch


class JointPIDReference(_Baseline, JointPIDController):
    """Inverse kinematics warm-started, ``qd_d = J(q_d)^+ V_d``, the PID with back-EMF
    feed-forward."""

    def reset(self) -> None:
        super().reset()
        self._q_d: FloatArray | None = None
        self._integral = np.zeros(self.robot.nv)

    def numpy_law(self, q, qd, x_d, v_d, J, e, ed, a_ref):  # type: ignore[no-untyped-def]
        p = self.params
        start = np.array(q) if self._q_d is None else self._q_d
        q_d, _ = self.task.solve(x_d, start, tol=1e-12, max_iter=5, damping=p.damping)
        self._q_d = q_d
        J_d = self.task.kinematics(q_d)[2]
        v_task = v_d[self.task.rows] if self.task.kind == "position" else np.r_[v_d, 0, 0, 0]
        qd_d = inverse(J_d, v_task, p.damping)
        err = q_d - q
        self._integral += err * self.T
        self.telemetry["q_d"][:] = q_d
        kb_r = self.motors.Kb / self.motors.r
        return p.kp * err + p.ki * self._integral + p.kd * (qd_d - qd) + kb_r * qd_d


class ComputedVoltageReference(_Baseline, ComputedVoltageController):
    """Computed torque on the nominal model (Pinocchio), through the nominal motor model."""

    def reset(self) -> None:
        super().reset()
        self._i_prev: FloatArray | None = None

    def numpy_law(self, q, qd, x_d, v_d, J, e, ed, a_ref):  # type: ignore[no-untyped-def]
        p, robot, m = self.params, self.robot, self.motors
        bias = robot.task_bias_acceleration(q, qd)[self.task.rows]
        qdd_ref = inverse(J, a_ref + p.kd * ed + p.kp * e - bias, p.damping)
        tau = robot.mass_matrix(q) @ qdd_ref + robot.coriolis(q, qd) + robot.gravity(q)
        current = (m.J / m.r * qdd_ref + m.B / m.r * qd + np.array(m.r) * tau) / m.Km
        di = 0.0 if self._i_prev is None else (current - self._i_prev) / self.T
        self._i_prev = current
        return np.array(m.R) * current + np.array(m.L) * di + m.Kb / m.r * qd


class FuzzyReference(FuzzyTaskSpaceController):
    """Eqs. 16, 23, 24, 29 with the damped least-squares inverse, the voltage scale and the
    null-space term, with numpy and the estimator's own numpy methods; with ``anti_windup`` a
    motor commanded at or beyond its limit does not adapt in the direction that drives it
    further, and every consequent is then kept within ``±v_max``."""

    def step(self, t: float, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
             a_d: FloatArray) -> FloatArray:  # fmt: skip
        p = self.params
        st = self._state
        m, n = self.m, self.n
        X, R, J = self.task.kinematics(q)
        V = J @ qd
        if st.flags[0] > 0.5:  # first tick: A_0 = 0, and the posture defaults to q
            A = np.zeros(m)
            st.flags[0] = 0.0
            if st.flags[1] > 0.5 and (self._k_null > 0.0 or self._d_null > 0.0):
                st.q_null[:] = q
                st.flags[1] = 0.0
        else:
            A = (V - st.v_prev) / self.T
        st.v_prev[:] = V
        e, ed, edd = self.task.errors(X, R, V, A, x_d, v_d, a_d)
        a_des = a_d[self.task.rows] if self.task.kind == "position" else np.r_[a_d, 0, 0, 0]
        pd = p.kd * ed + p.kp * e
        cols = [a_des + pd, edd + pd]
        if self._joint_premise:
            cols += [e, ed, edd]
        rhs = np.stack(cols, axis=1)
        Jh = p.jacobian_scale * J
        if self.inverse == "exact":
            sol = np.linalg.solve(Jh, rhs)
        else:
            sol = damped_solve(Jh, rhs, p.damping)
        premise = sol[:, 2:5] if self._joint_premise else np.stack([e, ed, edd], axis=1)
        w = self.estimator.weights(premise)
        f = self.estimator.output(w)
        scale = self.voltage_scale
        v = scale @ sol[:, 0] + f
        if self._k_null > 0.0 or self._d_null > 0.0:
            projector = np.eye(n) - damped_solve(Jh, Jh, p.damping)
            posture = self._k_null * (st.q_null - q) - self._d_null * qd
            v = v + scale @ (projector @ posture)
        s = scale @ sol[:, 1]
        tel = self.telemetry
        tel["ybar"][:] = self.estimator.ybar
        if p.anti_windup_on:  # conditional integration into saturation, then the projection
            v_max = np.asarray(self.motors.v_max, dtype=float)
            winding = ((v >= v_max) & (s > 0)) | ((v <= -v_max) & (s < 0))
            before = self.estimator.ybar.copy()
            self.estimator.update(w, s)
            self.estimator.ybar[winding] = before[winding]
            np.clip(self.estimator.ybar, -v_max[:, None], v_max[:, None],
                    out=self.estimator.ybar)  # fmt: skip
        else:
            self.estimator.update(w, s)
        tel["X"][:] = X
        tel["e"][:] = e
        tel["ed"][:] = ed
        tel["edd"][:] = edd
        tel["s"][:] = s
        tel["f"][:] = f
        tel["sigma_min"][...] = np.linalg.svd(J, compute_uv=False)[-1]
        return v


REFERENCES: dict[type[Controller], type[Controller]] = {
    TaskPDController: TaskPDReference,
    SlidingModeController: SlidingModeReference,
    JointPIDController: JointPIDReference,
    ComputedVoltageController: ComputedVoltageReference,
    FuzzyTaskSpaceController: FuzzyReference,
}
