"""Numpy evaluations of each controller's law as its module docstring writes it, for the tests
only: the controllers themselves run the one compiled implementation of each law (in each
controller's module of :mod:`voltarm.control`). Each reference subclasses its controller for the
parameters and the telemetry, measures the task with Pinocchio
(:class:`voltarm.control.common.TaskErrors`, :meth:`voltarm.robot.Task.kinematics`) and evaluates
the equations with numpy and LAPACK; the paper's estimator (:func:`fuzzy_weights` and the update
in :class:`FuzzyReference`) is written out here from :mod:`voltarm.control.fuzzy`'s docstring."""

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
from voltarm.control.common import TaskController
from voltarm.robot import damped_solve

FloatArray = np.ndarray


def inverse(J: FloatArray, rhs: FloatArray, damping: float) -> FloatArray:
    """``J^-1 rhs`` for a square J without damping, else the damped least-squares ``J^+ rhs``."""
    if J.shape[0] == J.shape[1] and damping == 0.0:
        return np.linalg.solve(J, rhs)
    return damped_solve(J, rhs, damping)


class _Baseline:
    """Measure, publish the standard telemetry, evaluate :meth:`numpy_law`; the null-space
    posture ``P (k_null (q_p - q) - d_null qd)``, ``P = I - Jh^+ Jh``, with ``q_p`` the config's
    posture or q at the first tick."""

    telemetry: dict[str, FloatArray]
    errors: Any
    params: Any

    def reset(self) -> None:
        super().reset()  # type: ignore[misc]
        ns = getattr(self.params, "null_space", None)
        self._q_p = None if ns is None or ns.posture is None else np.array(ns.posture)

    def posture(self, q: FloatArray, qd: FloatArray, Jh: FloatArray) -> FloatArray:
        """The null-space term (zeros when off)."""
        ns = self.params.null_space
        if ns.gain == 0.0 and ns.damping == 0.0:
            return np.zeros(q.shape[0])
        if self._q_p is None:
            self._q_p = np.array(q)
        projector = np.eye(q.shape[0]) - damped_solve(Jh, Jh, self.params.damping)
        return np.asarray(projector @ (ns.gain * (self._q_p - q) - ns.damping * qd))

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
    """``v = Sigma (Jh^-1 (a_ref + kd ed + kp e) + P (...))``."""

    def numpy_law(self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
                  J: FloatArray, e: FloatArray, ed: FloatArray,
                  a_ref: FloatArray) -> FloatArray:  # fmt: skip
        p = self.params
        Jh = p.jacobian_scale * J
        u = inverse(Jh, a_ref + p.kd * ed + p.kp * e, p.damping) + self.posture(q, qd, Jh)
        return np.asarray(self.voltage_scale @ u)


class SlidingModeReference(_Baseline, SlidingModeController):
    """``s = Sigma Jh^-1 (ed + lam e)``,
    ``v = Sigma (Jh^-1 (a_ref + lam ed) + P (...)) + K sat(s / phi)``."""

    def numpy_law(self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
                  J: FloatArray, e: FloatArray, ed: FloatArray,
                  a_ref: FloatArray) -> FloatArray:  # fmt: skip
        p = self.params
        Jh = p.jacobian_scale * J
        rhs = np.stack([a_ref + p.lam * ed, ed + p.lam * e], axis=1)
        sol = inverse(Jh, rhs, p.damping)
        s = self.voltage_scale @ sol[:, 1]
        self.telemetry["s"][:] = s
        switch = np.sign(s) if p.boundary == 0.0 else np.clip(s / p.boundary, -1.0, 1.0)
        return np.asarray(self.voltage_scale @ (sol[:, 0] + self.posture(q, qd, Jh))
                          + p.bound * switch)  # fmt: skip


class JointPIDReference(_Baseline, JointPIDController):
    """Inverse kinematics warm-started, ``qd_d = J(q_d)^+ V_d``, the PID with back-EMF
    feed-forward."""

    def reset(self) -> None:
        super().reset()
        self._q_d: FloatArray | None = None
        self._integral = np.zeros(self.robot.nv)

    def numpy_law(self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
                  J: FloatArray, e: FloatArray, ed: FloatArray,
                  a_ref: FloatArray) -> FloatArray:  # fmt: skip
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
        pid = p.kp * err + p.ki * self._integral + p.kd * (qd_d - qd)
        return np.asarray(self.voltage_scale @ pid + kb_r * qd_d)


class ComputedVoltageReference(_Baseline, ComputedVoltageController):
    """Computed torque on the nominal model (Pinocchio), through the nominal motor model."""

    def reset(self) -> None:
        super().reset()
        self._i_prev: FloatArray | None = None

    def numpy_law(self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
                  J: FloatArray, e: FloatArray, ed: FloatArray,
                  a_ref: FloatArray) -> FloatArray:  # fmt: skip
        p, robot, m = self.params, self.robot, self.motors
        bias = robot.task_bias_acceleration(q, qd)[self.task.rows]
        qdd_ref = inverse(J, a_ref + p.kd * ed + p.kp * e - bias, p.damping)
        qdd_ref = qdd_ref + self.posture(q, qd, J)
        tau = robot.mass_matrix(q) @ qdd_ref + robot.coriolis(q, qd) + robot.gravity(q)
        current = (m.J / m.r * qdd_ref + m.B / m.r * qd + np.array(m.r) * tau) / m.Km
        di = 0.0 if self._i_prev is None else (current - self._i_prev) / self.T
        self._i_prev = current
        return np.array(m.R) * current + np.array(m.L) * di + m.Kb / m.r * qd


def fuzzy_weights(u: FloatArray, centers: FloatArray, widths: FloatArray) -> FloatArray:
    """The normalised rule strengths ``w_i^l = z_i^l / sum_l z_i^l`` of n fuzzy systems with
    three inputs each, ``u`` (n, 3): two Gaussian sets per input, ``mu_N(u) = exp(-((u + c) /
    sigma)^2)``, ``mu_P(u) = exp(-((u - c) / sigma)^2)`` (eq. 21); rule l takes P for input j
    when bit ``2 - j`` of l is 1; ``z_i^l`` the product over the inputs (eq. 24), normalised
    from its logarithm less the largest (far from every center every ``z`` underflows)."""
    takes_p = ((np.arange(8)[:, None] >> np.arange(2, -1, -1)[None, :]) & 1).astype(bool)
    log_n = -(((u + centers) / widths) ** 2)
    log_p = -(((u - centers) / widths) ** 2)
    log_z = np.where(takes_p[None, :, :], log_p[:, None, :], log_n[:, None, :]).sum(axis=2)
    z = np.exp(log_z - log_z.max(axis=1, keepdims=True))
    return np.asarray(z / z.sum(axis=1, keepdims=True))


class FuzzyReference(FuzzyTaskSpaceController):
    """Eqs. 16, 23, 24, 29 with the damped least-squares inverse, the voltage scale and the
    null-space term, with numpy: the estimator's weights (:func:`fuzzy_weights`), its
    center-average output ``f_i = sum_l ybar_i^l w_i^l`` (eq. 23) and the gradient step
    ``ybar_i^l += alpha w_i^l s_i`` (eq. 29), whose own consequents it keeps; with
    ``anti_windup`` a motor commanded at or beyond its limit does not adapt in the direction
    that drives it further, and every consequent is then kept within ``±v_max``."""

    def reset(self) -> None:
        super().reset()
        p = self.params
        self._ybar = np.full((self.n, 8), float(p.initial_consequents))
        self._v_before: FloatArray | None = None
        posture = p.null_space.posture
        self._q_posture = None if posture is None else np.array(posture, dtype=float)

    def step(self, t: float, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
             a_d: FloatArray) -> FloatArray:  # fmt: skip
        p = self.params
        m, n = self.m, self.n
        k_null, d_null = p.null_space.gain, p.null_space.damping
        X, R, J = self.task.kinematics(q)
        V = J @ qd
        A = np.zeros(m) if self._v_before is None else (V - self._v_before) / self.T  # A_0 = 0
        self._v_before = V
        if self._q_posture is None and (k_null > 0.0 or d_null > 0.0):
            self._q_posture = np.array(q)  # the posture defaults to q at the first tick
        e, ed, edd = self.task.errors(X, R, V, A, x_d, v_d, a_d)
        a_des = a_d[self.task.rows] if self.task.kind == "position" else np.r_[a_d, 0, 0, 0]
        pd = p.kd * ed + p.kp * e
        joint_premise = p.premise == "joint"
        cols = [a_des + pd, edd + pd]
        if joint_premise:
            cols += [e, ed, edd]
        rhs = np.stack(cols, axis=1)
        Jh = p.jacobian_scale * J
        exact = p.inverse == "exact"
        sol = np.linalg.solve(Jh, rhs) if exact else damped_solve(Jh, rhs, p.damping)
        premise = sol[:, 2:5] if joint_premise else np.stack([e, ed, edd], axis=1)
        mb = p.membership
        centers = np.array([mb.e.center, mb.ed.center, mb.edd.center])
        widths = np.array([mb.e.width, mb.ed.width, mb.edd.width])
        w = fuzzy_weights(premise, centers, widths)
        f = np.sum(self._ybar * w, axis=1)
        scale = self.voltage_scale
        v = scale @ sol[:, 0] + f
        if k_null > 0.0 or d_null > 0.0:
            projector = np.eye(n) - damped_solve(Jh, Jh, p.damping)
            posture = k_null * (self._q_posture - q) - d_null * qd
            v = v + scale @ (projector @ posture)
        s = scale @ sol[:, 1]
        tel = self.telemetry
        tel["ybar"][:] = self._ybar
        step = p.alpha * s[:, None] * w
        if p.anti_windup:  # conditional integration into saturation, then the projection
            v_max = np.asarray(self.motors.v_max, dtype=float)
            winding = ((v >= v_max) & (s > 0)) | ((v <= -v_max) & (s < 0))
            step[winding] = 0.0
            self._ybar = np.clip(self._ybar + step, -v_max[:, None], v_max[:, None])
        else:
            self._ybar = self._ybar + step
        tel["X"][:] = X
        tel["e"][:] = e
        tel["ed"][:] = ed
        tel["edd"][:] = edd
        tel["s"][:] = s
        tel["f"][:] = f
        tel["sigma_min"][...] = np.linalg.svd(J, compute_uv=False)[-1]
        return v


REFERENCES: dict[type[Controller], type[TaskController]] = {
    TaskPDController: TaskPDReference,
    SlidingModeController: SlidingModeReference,
    JointPIDController: JointPIDReference,
    ComputedVoltageController: ComputedVoltageReference,
    FuzzyTaskSpaceController: FuzzyReference,
}
