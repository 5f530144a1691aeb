"""What the simulation loop needs of a controller: the :class:`Controller` protocol.

The loop owns time: it calls :meth:`Controller.step` once per tick ``t_k = k T``, from ``t = 0``,
and records what the controller publishes in :attr:`Controller.telemetry`. The controllers of
:mod:`voltarm.control` implement it (their base, :class:`voltarm.control.Controller`); the loop
imports none of them, and :func:`voltarm.sim.simulate` refuses a controller whose sampling period
``T`` is not the loop's.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from voltarm.kernels.loop import ControllerKernel

FloatArray = np.ndarray


@runtime_checkable
class Controller(Protocol):
    """A discrete-time voltage controller as the loop sees it."""

    #: Its name in the record (``meta["controller"]``).
    name: str
    #: The sampling period its law is discretised for [s]: the loop's, or the run is refused.
    T: float
    #: Arrays the controller overwrites at every tick; the loop records one row of each per tick.
    telemetry: dict[str, FloatArray]

    def reset(self) -> None:
        """Forget all internal state (estimates, previous measurements) before a run."""
        ...

    def step(
        self,
        t: float,
        q: FloatArray,
        qd: FloatArray,
        x_d: FloatArray,
        v_d: FloatArray,
        a_d: FloatArray,
    ) -> FloatArray:
        """The commanded motor voltages [V] at tick time ``t`` from the measured ``q, qd`` and
        the desired task position, velocity and acceleration (before the amplifier)."""
        ...

    def compiled_tick(self, record: dict[str, FloatArray]) -> ControllerKernel | None:
        """The tick as a compiled kernel bound to the run's ``record`` (``v_cmd`` and the
        telemetry, a row per tick), or None: the run then takes the Python loop."""
        ...
