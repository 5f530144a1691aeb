"""The record's ``psi``: the lumped uncertainty that a controller's estimator is meant to learn,
from the plant's true state.

A controller whose law has an estimate ``f`` of a lumped uncertainty offers
``lumped_law()``, the known terms of its voltage (a :class:`voltarm.kernels.lumped.LumpedLaw`,
or None); the paper's controller does. The record then has ``psi`` beside ``f``, at every kept
tick: ``psi = v - Sigma Jh^+ A - v_null`` (:mod:`voltarm.kernels.lumped`) with the voltage the
amplifier applied, and the task acceleration ``A = J qdd + Jdot qd`` of the plant itself at its
true state (its payload, motor parameters and friction), not what the controller measured.
``s - (psi - f)`` is what the law's backward difference of the task velocity (and a sensor, and
the amplifier's saturation) leave: it vanishes as the sampling period does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from voltarm.kernels.lumped import LumpedLaw, law_tuple, lumped_rows
from voltarm.plants import Plant

FloatArray = np.ndarray

#: The record's name of the lumped uncertainty, (N, n) [V].
PSI = "psi"


class LumpedTruth:
    """Computes ``psi`` of rows of a run's record.

    Args:
        plant: The plant: its compiled model (``kernel_model``), or else its ``derivative``
            and its robot's model (Pinocchio's frame acceleration, for a plant without
            compiled kernels).
        law: The controller's known terms.
    """

    def __init__(self, plant: Any, law: LumpedLaw) -> None:
        self.n = n = int(plant.n)
        self._law = law_tuple(law)
        model = getattr(plant, "kernel_model", None)
        self._compiled = model is not None
        if model is not None:
            self._plant = (tuple(model[0]), tuple(model[1]))
        else:  # the law's kinematics, and a drive of the same type that is not read
            self._plant = (tuple(law.tree), tuple(np.zeros(n) for _ in range(7)))
            self._derivative = plant.derivative
            robot = plant.robot
            self._model, self._frame = robot.model, robot.frame_id
            self._data = robot.model.createData()

    def _task_accelerations(self, q: FloatArray, qd: FloatArray, current: FloatArray,
                            v: FloatArray, phi: FloatArray) -> FloatArray:  # fmt: skip
        """The task frame's accelerations (N, 6) of a plant without compiled kernels: its
        derivative's ``qdd``, then Pinocchio's classical frame acceleration."""
        n, model, data = self.n, self._model, self._data
        acc = np.empty((q.shape[0], 6))
        world = pin.LOCAL_WORLD_ALIGNED
        for j in range(q.shape[0]):
            x = np.concatenate([q[j], qd[j], current[j]])
            qdd = np.asarray(self._derivative(x, v[j], phi[j]))[n : 2 * n]
            pin.forwardKinematics(model, data, q[j], qd[j], qdd)
            pin.updateFramePlacements(model, data)
            a = pin.getFrameClassicalAcceleration(model, data, self._frame, world)
            acc[j, :3], acc[j, 3:] = a.linear, a.angular
        return acc

    def fill(self, q: FloatArray, qd: FloatArray, current: FloatArray, v: FloatArray,
             phi: FloatArray) -> FloatArray:  # fmt: skip
        """``psi`` (N, n) [V] of rows of the true ``q, qd, I``, the applied ``v`` and ``phi``."""
        q, qd, current, v, phi = (np.ascontiguousarray(a, dtype=float)
                                  for a in (q, qd, current, v, phi))  # fmt: skip
        if self._compiled:
            acc = np.empty((q.shape[0], 6))
        else:
            acc = self._task_accelerations(q, qd, current, v, phi)
        out = np.empty_like(q)
        rows: Any = lumped_rows
        rows(q, qd, current, v, phi, *self._plant, self._compiled, acc, self._law, out)
        return out


def lumped_truth(plant: Plant, controller: Any) -> LumpedTruth | None:
    """The ``psi`` of a run, or None: the controller has no ``lumped_law`` (no estimator) or
    no compiled kinematics for it, or the plant offers neither its compiled model nor its
    derivative and robot."""
    offer = getattr(controller, "lumped_law", None)
    law = offer() if callable(offer) else None
    if law is None:
        return None
    compiled = getattr(plant, "kernel_model", None) is not None
    if not compiled and not (callable(getattr(plant, "derivative", None))
                             and hasattr(plant, "robot")):  # fmt: skip
        return None
    return LumpedTruth(plant, law)
