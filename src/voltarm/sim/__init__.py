"""The discrete-time simulation loop and its result record."""

from voltarm.sim.loop import simulate
from voltarm.sim.result import SIGNAL_UNITS, SimResult
from voltarm.sim.timing import compute_substeps, compute_ticks

__all__ = ["SIGNAL_UNITS", "SimResult", "compute_substeps", "compute_ticks", "simulate"]
