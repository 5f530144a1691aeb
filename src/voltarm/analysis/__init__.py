"""Metrics and figures of a run; they only read the :class:`~voltarm.sim.SimResult`."""

from voltarm.analysis.metrics import METRICS, error_norm, format_table, summary

__all__ = ["METRICS", "error_norm", "format_table", "summary"]
