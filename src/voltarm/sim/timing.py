"""Time in the loop: ticks of the sampling period T, RK4 substeps of ``T / n``, and their limits.

The loop counts integer ticks ``k`` (``t_k = k T``, never a running sum) and integrates the plant
over each period with a whole number of RK4 steps (dm_control's ``compute_n_steps``: the plant
step must divide the sampling period). This module is the one place where a duration becomes
ticks, where ``integration.step`` or ``integration.substeps`` becomes a number of substeps
(:func:`requested_substeps`; ``auto`` is :func:`voltarm.sim.step_size.plant_step`'s), where the
run's size is bounded (:data:`MAX_TICKS`, :data:`MAX_SUBSTEPS`, :data:`MAX_PLANT_STEPS`), and
where the controller's sampling period is checked against the loop's (:func:`check_periods`).
"""

from __future__ import annotations

import numpy as np

from voltarm.errors import TimingError
from voltarm.plants import FixedStepPlant, Plant
from voltarm.sim.controller import Controller

#: Relative tolerance of "a whole number of" (periods in a duration, steps in a period).
RTOL = 1e-9
#: The most controller ticks a run may have (about 14 h at 1 ms): a larger count is refused
#: before anything is allocated.
MAX_TICKS = 50_000_000
#: The most RK4 steps per sampling period (``integration.substeps``, or a ``step`` that
#: divides T), and the most ``substeps: auto`` may choose.
MAX_SUBSTEPS = 1_000_000
#: The most RK4 steps a run may take in all (ticks x substeps), refused before the run.
MAX_PLANT_STEPS = 5_000_000_000


def compute_substeps(
    sampling_period: float, plant_step: float | None = None, substeps: int | None = None
) -> int:
    """Number of plant steps per sampling period.

    Args:
        sampling_period: T [s], > 0.
        plant_step: Plant integration step [s]; must divide T.
        substeps: Or directly the number of steps per period (>= 1).

    Returns:
        The number of substeps.

    Raises:
        TimingError: If T is not positive, both or neither of ``plant_step`` and ``substeps``
            are given, the plant step does not divide T, or it makes more than
            :data:`MAX_SUBSTEPS` steps per period.
    """
    if not np.isfinite(sampling_period) or sampling_period <= 0:
        raise TimingError(f"sampling period must be > 0 [s], got {sampling_period}")
    if (plant_step is None) == (substeps is None):
        raise TimingError("give exactly one of the plant step [s] and the number of substeps")
    if substeps is not None:
        if int(substeps) != substeps or substeps < 1:
            raise TimingError(f"substeps must be a whole number >= 1, got {substeps}")
        return int(substeps)
    assert plant_step is not None
    if not plant_step > 0:
        raise TimingError(f"plant step must be > 0 [s], got {plant_step}")
    ratio = sampling_period / plant_step
    if not np.isfinite(ratio) or ratio > MAX_SUBSTEPS:
        raise TimingError(
            f"the plant step {plant_step:g} s is {ratio:.3g} steps per sampling period "
            f"({sampling_period:g} s): more than the {MAX_SUBSTEPS:g} a period may have"
        )
    n = round(ratio)
    if n < 1 or abs(ratio - n) > RTOL * max(1.0, ratio):
        lower = sampling_period / max(1, int(np.floor(ratio)))
        upper = sampling_period / (int(np.floor(ratio)) + 1)
        raise TimingError(
            f"the plant step {plant_step:g} s does not divide the sampling period "
            f"{sampling_period:g} s (ratio {ratio:.6g}); valid steps are T / n, e.g. "
            f"{lower:g} s or {upper:g} s"
        )
    return int(n)


def requested_substeps(
    sampling_period: float, step: float | None, substeps: int | str
) -> int | None:
    """The configured RK4 steps per period (``integration.step`` or ``integration.substeps``),
    or None for ``substeps: auto`` (chosen from the plant by
    :func:`voltarm.sim.step_size.plant_step`).

    Raises:
        TimingError: If the step does not divide the sampling period.
    """
    if step is not None:
        return compute_substeps(sampling_period, plant_step=step)
    if substeps == "auto":
        return None
    return compute_substeps(sampling_period, substeps=int(substeps))


def compute_ticks(duration: float, sampling_period: float) -> int:
    """Number of controller ticks in ``duration``.

    Raises:
        TimingError: If the duration is not a positive whole multiple of T.
    """
    if not np.isfinite(duration) or duration <= 0:
        raise TimingError(f"duration must be > 0 [s], got {duration}")
    ratio = duration / sampling_period
    if not np.isfinite(ratio) or ratio > MAX_TICKS:
        raise TimingError(
            f"duration {duration:g} s at a sampling period of {sampling_period:g} s is "
            f"{ratio:.3g} ticks, more than the {MAX_TICKS:.3g} a run may have; use a longer "
            "sampling period or a shorter duration"
        )
    n = round(ratio)
    if n < 1 or abs(ratio - n) > RTOL * max(1.0, ratio):
        raise TimingError(
            f"duration {duration:g} s is not a whole number of sampling periods "
            f"({sampling_period:g} s); e.g. {max(n, 1) * sampling_period:g} s"
        )
    return int(n)


def check_plant_steps(ticks: int, substeps: int, hint: str = "") -> None:
    """Refuse a run of more than :data:`MAX_PLANT_STEPS` RK4 steps in all.

    Raises:
        TimingError: Naming the ticks and substeps (``hint``: what to change, appended).
    """
    if ticks * substeps > MAX_PLANT_STEPS:
        raise TimingError(
            f"{ticks} ticks x {substeps} RK4 substeps = {ticks * substeps:.3g} plant steps, "
            f"more than the {MAX_PLANT_STEPS:.3g} a run may take; use a shorter duration{hint}"
        )


def check_periods(
    sampling_period: float, substeps: int, controller: Controller, plant: Plant
) -> None:
    """Refuse a controller, or a plant with a fixed step, built for another sampling period.

    Args:
        sampling_period: The loop's T [s]. substeps: Its RK4 steps per period.
        controller: Its ``T`` is the period its law was designed and discretised for.
        plant: A :class:`~voltarm.plants.FixedStepPlant` (one whose step is part of its model,
            as MuJoCo's) must have been built for T and the substeps; any other plant takes
            the loop's.

    Raises:
        TimingError: In one line, naming both periods.
    """
    periods = [("controller", controller.T, sampling_period)]
    if isinstance(plant, FixedStepPlant):
        periods.append(("plant", plant.sampling_period, sampling_period))
        if plant.substeps != substeps:
            raise TimingError(
                f"the plant's step is fixed at {plant.substeps} substeps per period, not the "
                f"loop's {substeps}; build the plant for the run's substeps"
            )
    for what, period, loop in periods:
        if not abs(float(period) - loop) <= RTOL * loop:
            raise TimingError(
                f"the {what}'s sampling period {float(period):g} s is not the loop's "
                f"{loop:g} s; build the {what} for the run's sampling period"
            )
