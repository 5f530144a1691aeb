"""Studies over many runs, for Python users: ``compare`` (controllers or settings side by side on
the same scenarios) and ``sweep`` (a grid, a seeded random sample or a Monte Carlo study with
``samples:`` over any config keys, run in parallel on Dask distributed).

The code lives in :mod:`voltarm.studies`; this module gathers what a user calls. The spec
format is in :mod:`voltarm.studies.spec`::

    from voltarm.study import compare, sweep

    compare("configs/compare_scara.yaml", "runs")
    sweep("configs/sweep_scara_jacobian.yaml", "runs", workers=2)
"""

from voltarm.studies.compare import compare
from voltarm.studies.montecarlo import summarise, wilson_interval
from voltarm.studies.runner import run_point
from voltarm.studies.spec import (
    CompareSpec,
    Distribution,
    RandomSample,
    SampleSpec,
    Scenario,
    Success,
    SweepSpec,
    read_spec,
)
from voltarm.studies.sweep import sweep, sweep_points
from voltarm.studies.sweep_folder import point_id, sweep_identity
from voltarm.studies.table import METRIC_KEYS, StudyResult, format_counts, status_counts

__all__ = [
    "METRIC_KEYS",
    "CompareSpec",
    "Distribution",
    "RandomSample",
    "SampleSpec",
    "Scenario",
    "StudyResult",
    "Success",
    "SweepSpec",
    "compare",
    "format_counts",
    "point_id",
    "read_spec",
    "run_point",
    "status_counts",
    "summarise",
    "sweep",
    "sweep_identity",
    "sweep_points",
    "wilson_interval",
]
