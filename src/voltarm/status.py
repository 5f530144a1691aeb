"""Why a sampling period of a run stopped: the status codes of every loop and every plant.

A plant's :meth:`~voltarm.plants.Plant.advance` returns :attr:`Status.OK`,
:attr:`Status.NON_FINITE_STATE`, :attr:`Status.JOINT_LIMIT` or :attr:`Status.OVERHEATED`; the
loop adds the controller's stops (:attr:`Status.NON_FINITE_VOLTAGE`, :attr:`Status.SINGULAR`).
This enumeration is the only definition: the compiled kernels compile its values in
(``_OK = int(Status.OK)`` in
:mod:`voltarm.kernels.plant` and :mod:`voltarm.kernels.loop`; an ``IntEnum`` member compares
equal to its integer, and the kernels' cache is keyed by this file too), and
:func:`voltarm.sim.stops.stop_error` turns every non-OK status into its exception, once.
"""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """The outcome of one tick (controller update plus one sampling period of the plant)."""

    #: The tick went through.
    OK = 0
    #: The plant state became non-finite.
    NON_FINITE_STATE = 1
    #: A joint left its position limits (by more than the limit tolerance).
    JOINT_LIMIT = 2
    #: The controller's voltage became non-finite.
    NON_FINITE_VOLTAGE = 3
    #: The smallest singular value of the task Jacobian fell below the monitor's limit.
    SINGULAR = 4
    #: A motor's winding passed ``monitor.max_winding_temperature``.
    OVERHEATED = 5
