"""The record's ``psi``: the lumped uncertainty that a controller's estimator is meant to learn,
from the plant's true state.

``docs/gains.md`` (section 2) writes the plant as the law sees it,

    v = Sigma Jh^+ A + v_null + psi                                                   [V]

with ``A = J(q) qdd + Jdot(q, qd) qd`` the task acceleration, ``v_null`` the law's null-space
posture term (zero on a square task), and ``psi`` everything else: back-EMF, gravity,
Coriolis, friction, the armature's resistance and inductance, and the errors of ``Sigma`` and
``Jh``. The law's adaptation error is then ``s = psi - f`` (with the acceleration the law
measures, the backward difference of ``J qd`` over a tick, in place of the true one), and its
estimator ``f`` is meant to learn ``psi``.

A controller whose law has such an estimator offers ``lumped_law()`` (a :class:`LumpedLaw`:
the known terms of its voltage); the paper's controller does. The record then has ``psi``
beside ``f`` at every kept tick, computed from the plant, not from what the controller
measured: the task frame's acceleration and Jacobian at the true ``q, qd, I`` with the applied
``v`` and ``phi`` (the plant's payload, motor parameters and friction;
:func:`voltarm.kernels.lumped.plant_rows`, or Pinocchio's frame acceleration of the plant's
derivative for a plant without compiled kernels), and the applied voltage on the left (the
circuit's ``R I + L dI/dt + Kb qd / r + phi``, exactly). ``s - (psi - f)`` is what the law's
backward difference (and a sensor, and the amplifier's saturation) leave: it vanishes as the
sampling period does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from voltarm.compile_ahead import wait_for
from voltarm.kernels.lumped import plant_rows
from voltarm.kernels.rigid_body import new_workspace
from voltarm.plants import Plant

FloatArray = np.ndarray

#: The record's name of the lumped uncertainty, (N, n) [V].
PSI = "psi"


@dataclass(frozen=True)
class LumpedLaw:
    """The terms of a task-space law's voltage that it knows: ``Sigma Jh^+ A`` and
    ``Sigma (I - Jh^+ Jh) (k_null (q_null - q) - d_null qd)``.

    Attributes:
        rows: The tracked linear rows of the frame Jacobian (0-2). pose: The three angular rows
            follow (a pose task).
        frame: The task frame ``(joint, rotation, position)`` as the kernels index it.
        scale: ``jacobian_scale``: the law inverts ``Jh = scale J``.
        exact: Exact inverse of a square Jh (else damped least squares). damping: Its lambda.
        vscale: The voltage scale ``Sigma`` [V s^2/rad], (n, n).
        k_null: Null-space posture gain (0: off). d_null: Its damping.
        q_null: The posture [rad], (n,): the law's own array (it takes q at its first tick).
    """

    rows: FloatArray
    pose: bool
    frame: tuple[int, FloatArray, FloatArray]
    scale: float
    exact: bool
    damping: float
    vscale: FloatArray
    k_null: float
    d_null: float
    q_null: FloatArray

    def known(self, q: FloatArray, qd: FloatArray, acc: FloatArray, jac: FloatArray
              ) -> FloatArray:  # fmt: skip
        """``Sigma (Jh^+ A + v_null)`` [V], (N, n), of rows of ``q, qd``, the frame's
        accelerations ``acc`` (N, 6) and Jacobians ``jac`` (N, 6, n)."""
        rows = [int(r) for r in self.rows] + ([3, 4, 5] if self.pose else [])
        Jh = self.scale * jac[:, rows, :]
        terms = _inverse_apply(Jh, acc[:, rows, None], self.exact, self.damping)[..., 0]
        if self.k_null > 0.0 or self.d_null > 0.0:  # as the law: I - Jh^+ Jh, damped
            w = self.k_null * (self.q_null - q) - self.d_null * qd
            P = _inverse_apply(Jh, Jh, False, self.damping)
            terms = terms + w - np.einsum("kij,kj->ki", P, w)
        return np.asarray(np.einsum("ij,kj->ki", self.vscale, terms))


def _inverse_apply(Jh: FloatArray, rhs: FloatArray, exact: bool, damping: float) -> FloatArray:
    """``Jh^-1 rhs`` (exact, square) or the damped least-squares ``Jh^+ rhs`` of stacks
    (K, m, n) and (K, m, c), as :func:`voltarm.kernels.task.inverse_apply` of each."""
    if exact:
        return np.asarray(np.linalg.solve(Jh, rhs))
    m, n = Jh.shape[1:]
    JT = np.swapaxes(Jh, 1, 2)
    lam2 = damping * damping
    if m <= n:
        return np.asarray(JT @ np.linalg.solve(Jh @ JT + lam2 * np.eye(m), rhs))
    return np.asarray(np.linalg.solve(JT @ Jh + lam2 * np.eye(n), JT @ rhs))


class LumpedTruth:
    """Computes ``psi`` of rows of a run's record.

    Args:
        plant: The plant: its compiled model (``kernel_model``), or else its ``derivative``
            and its robot (Pinocchio's frame acceleration and Jacobian).
        law: The controller's known terms.
    """

    def __init__(self, plant: Any, law: LumpedLaw) -> None:
        self.n = int(plant.n)
        self.law = law
        model = getattr(plant, "kernel_model", None)
        self._model = None if model is None else (tuple(model[0]), tuple(model[1]))
        joint, rot, pos = law.frame  # the layouts of plant_rows' one compilation
        self._frame = (int(joint), np.asfortranarray(rot, dtype=float),
                       np.ascontiguousarray(pos, dtype=float))  # fmt: skip
        if model is None:
            robot = plant.robot
            self._derivative = plant.derivative
            self._pin = (robot.model, robot.model.createData(), robot.frame_id)

    def _pinocchio_motion(self, x: FloatArray, v: FloatArray, phi: FloatArray) -> (
        tuple[FloatArray, FloatArray]
    ):  # fmt: skip
        """The frame's accelerations and Jacobians at rows x of the plant's state, for a plant
        without compiled kernels: its derivative's ``qdd``, then Pinocchio's classical frame
        acceleration."""
        n, (model, data, frame) = self.n, self._pin
        acc, jac = np.empty((x.shape[0], 6)), np.empty((x.shape[0], 6, n))
        world = pin.LOCAL_WORLD_ALIGNED
        for j in range(x.shape[0]):
            q, qd = x[j, :n], x[j, n : 2 * n]
            qdd = np.asarray(self._derivative(x[j], v[j], phi[j]))[n : 2 * n]
            pin.forwardKinematics(model, data, q, qd, qdd)
            pin.updateFramePlacements(model, data)
            a = pin.getFrameClassicalAcceleration(model, data, frame, world)
            acc[j, :3], acc[j, 3:] = a.linear, a.angular
            jac[j] = pin.computeFrameJacobian(model, data, q, frame, world)
        return acc, jac

    def fill(self, q: FloatArray, qd: FloatArray, current: FloatArray, v: FloatArray,
             phi: FloatArray, extra: tuple[FloatArray, ...] = ()) -> FloatArray:  # fmt: skip
        """``psi`` (N, n) [V] of rows of the true ``q, qd, I``, the applied ``v`` and ``phi``;
        ``extra``: the rows of the state's blocks after ``I`` (the plant's ``state_blocks``:
        the winding and housing temperatures, the LuGre bristles, whose torque moves the
        joints)."""
        q, qd, current, v, phi = (np.ascontiguousarray(a, dtype=float)
                                  for a in (q, qd, current, v, phi))  # fmt: skip
        x = np.concatenate([q, qd, current, *extra], axis=1)  # the plant's whole state
        if self._model is None:
            acc, jac = self._pinocchio_motion(x, v, phi)
        else:
            N, n = q.shape
            acc, jac = np.empty((N, 6)), np.empty((N, 6, n))
            rows: Any = plant_rows
            wait_for(plant_rows)  # a first run may compile it in a worker
            rows(x, v - phi, *self._model, tuple(new_workspace(n)), np.empty_like(x),
                 self._frame, acc, jac)  # fmt: skip
        return np.asarray(v - self.law.known(q, qd, acc, jac))


def lumped_truth(plant: Plant, controller: Any) -> LumpedTruth | None:
    """The ``psi`` of a run, or None: the controller has no ``lumped_law`` (no estimator), or
    the plant offers neither its compiled model nor its derivative and robot."""
    offer = getattr(controller, "lumped_law", None)
    law = offer() if callable(offer) else None
    if law is None:
        return None
    compiled = getattr(plant, "kernel_model", None) is not None
    if not compiled and not (callable(getattr(plant, "derivative", None))
                             and hasattr(plant, "robot")):  # fmt: skip
        return None
    return LumpedTruth(plant, law)
