"""The record's ``psi``: the lumped uncertainty that a controller's estimator is meant to learn,
from the plant's true state.

A controller whose law has an estimate ``f`` of a lumped uncertainty offers
``lumped_law()``, the known terms of its voltage (a :class:`voltarm.kernels.lumped.LumpedLaw`,
or None); the paper's controller does. The record then has ``psi`` beside ``f``, at every kept
tick: ``psi = v - Sigma Jh^+ A - v_null`` (:mod:`voltarm.kernels.lumped`) with the voltage the
amplifier applied, the task acceleration ``A = J qdd + Jdot qd`` at the plant's true ``q, qd``,
and ``qdd`` from the plant's own derivative (its payload, motor parameters and friction), not
from what the controller measured. ``s - (psi - f)`` is what the law's backward difference of
the task velocity (and a sensor, and the amplifier's saturation) leave: it vanishes as the
sampling period does.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from voltarm.kernels.lumped import LumpedLaw, lumped_rows, true_accelerations
from voltarm.kernels.rigid_body import new_workspace
from voltarm.plants import Plant

FloatArray = np.ndarray

#: The record's name of the lumped uncertainty, (N, n) [V].
PSI = "psi"


class LumpedTruth:
    """Computes ``psi`` of rows of a run's record.

    Args:
        plant: The plant: its compiled model (``kernel_model``) or its ``derivative``.
        law: The controller's known terms.
    """

    def __init__(self, plant: Any, law: LumpedLaw) -> None:
        self.law = law
        self.n = int(plant.n)
        model = getattr(plant, "kernel_model", None)
        self._model = None if model is None else (tuple(model[0]), tuple(model[1]),
                                                  tuple(new_workspace(self.n)))  # fmt: skip
        self._derivative = getattr(plant, "derivative", None)

    def fill(self, q: FloatArray, qd: FloatArray, current: FloatArray, v: FloatArray,
             phi: FloatArray) -> FloatArray:  # fmt: skip
        """``psi`` (N, n) [V] of rows of the true ``q, qd, I``, the applied ``v`` and ``phi``."""
        q, qd, current, v, phi = (np.ascontiguousarray(a, dtype=float)
                                  for a in (q, qd, current, v, phi))  # fmt: skip
        qdd = np.empty_like(q)
        if self._model is not None:
            accelerations: Any = true_accelerations
            accelerations(q, qd, current, v, phi, *self._model, qdd)
        else:  # a plant without compiled kernels (Pinocchio's): its derivative, row by row
            n = self.n
            for j in range(q.shape[0]):
                x = np.concatenate([q[j], qd[j], current[j]])
                qdd[j] = np.asarray(self._derivative(x, v[j], phi[j]))[n : 2 * n]  # type: ignore[misc]
        out = np.empty_like(q)
        rows: Any = lumped_rows
        rows(q, qd, qdd, v, self.law, out)
        return out


def lumped_truth(plant: Plant, controller: Any) -> LumpedTruth | None:
    """The ``psi`` of a run, or None: the controller has no ``lumped_law`` (no estimator) or
    no compiled kinematics for it, or the plant offers neither its compiled model nor its
    derivative."""
    offer = getattr(controller, "lumped_law", None)
    law = offer() if callable(offer) else None
    if law is None:
        return None
    if getattr(plant, "kernel_model", None) is None and not callable(
        getattr(plant, "derivative", None)
    ):
        return None
    return LumpedTruth(plant, law)
