"""Why a run stopped, in words: the one translation of a :class:`~voltarm.status.Status` into
its exception, for both loops (:func:`stop_error`)."""

from __future__ import annotations

import numpy as np

from voltarm.errors import (
    JointLimitError,
    NonFiniteStateError,
    NonFiniteVoltageError,
    OverheatingError,
    SimulationError,
    SingularityError,
)
from voltarm.plants import ElectricArm, Plant
from voltarm.status import Status

FloatArray = np.ndarray


def stop_error(
    status: int,
    k: int,
    T: float,
    plant: Plant,
    x: FloatArray,
    sigma: float = float("nan"),
    singular_value_min: float = 0.0,
) -> SimulationError:
    """The exception of a run that stopped at tick k with ``status`` (the one translation of a
    :class:`~voltarm.status.Status`, for both loops).

    Args:
        status: Not ``OK``.
        k: The tick that stopped. The controller's stops happen at ``t_k = k T``, the plant's
            at the end of the period, ``t_{k+1}``.
        T: Sampling period [s].
        plant: The plant, which names the state entries and the joint limits.
        x: The state: the offending one after a plant stop.
        sigma: The task Jacobian's smallest singular value at tick k (``SINGULAR``).
        singular_value_min: The monitor's limit (``SINGULAR``).
    """
    if status == Status.NON_FINITE_VOLTAGE:
        return NonFiniteVoltageError(
            f"the controller's voltage became non-finite at t = {k * T:.6g} s"
        )
    if status == Status.SINGULAR:
        return SingularityError(
            f"the arm came too close to a singularity at t = {k * T:.6g} s: smallest singular "
            f"value of the task Jacobian {sigma:.3g} < {singular_value_min:g} "
            "(monitor.singular_value_min)"
        )
    t = (k + 1) * T
    if status == Status.NON_FINITE_STATE:
        where = plant.describe_state(np.flatnonzero(~np.isfinite(x)))
        return NonFiniteStateError(f"the plant state became non-finite at t = {t:.6g} s: {where}")
    if status == Status.JOINT_LIMIT:
        q = x[: plant.n]
        j = plant.limit_violation(q)
        assert j is not None, "JOINT_LIMIT without a joint outside its limits"
        lo, hi = plant.joint_limits(j)
        name = plant.description.joint_names[j]
        return JointLimitError(
            f"joint {name!r} left its limits at t = {t:.6g} s: "
            f"q = {q[j]:.6g}, limits [{lo:g}, {hi:g}]"
        )
    if status == Status.OVERHEATED:
        j = plant.overheated(x) if isinstance(plant, ElectricArm) else None
        if j is not None and isinstance(plant, ElectricArm):
            th = plant.electric.thermal
            assert th is not None
            return OverheatingError(
                f"the winding of joint {plant.description.joint_names[j]!r} reached "
                f"{x[3 * plant.n + j]:.4g} °C at t = {t:.6g} s, above "
                f"monitor.max_winding_temperature = {th.stop_above:g} °C"
            )
    return SimulationError(f"the run stopped at t = {k * T:.6g} s with status {status}")
