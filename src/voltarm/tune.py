"""The tuner, for Python users: an Optuna search over controller gains whose trials run in
parallel on Dask distributed (``voltarm tune``).

The code lives in :mod:`voltarm.studies` (:mod:`voltarm.studies.tuner` and the ``tune_*``
modules beside it, whose docstrings say what is searched, how a trial is scored and what is
written); this module gathers what a user calls::

    from voltarm.tune import Objective, format_result, tune

    result = tune("configs/scara_sim1.yaml", "runs", trials=20, workers=2,
                  overrides=["duration=2"], objective=Objective(saturation_weight=1.0))
    print(format_result(result))
"""

from voltarm.studies.tune_journal import STUDY_NAME
from voltarm.studies.tune_objective import PENALTY, Objective
from voltarm.studies.tune_outputs import TuneResult, failure_summary, format_result
from voltarm.studies.tune_scenarios import parse_scenarios
from voltarm.studies.tune_space import ParamSpec, check_params, current_value, default_params
from voltarm.studies.tuner import tune

__all__ = [
    "PENALTY",
    "STUDY_NAME",
    "Objective",
    "ParamSpec",
    "TuneResult",
    "check_params",
    "current_value",
    "default_params",
    "failure_summary",
    "format_result",
    "parse_scenarios",
    "tune",
]
