"""Reproducible tuning: the same seed gives the same trials and the same best trial on one and
on two workers of a real local Dask cluster (Simulation 1 cut to 0.3 s)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from conftest import CONFIGS
from voltarm.errors import ConfigError
from voltarm.studies.tune_journal import STARTUP_TRIALS
from voltarm.tune import tune

SIM1 = str(CONFIGS / "scara_sim1.yaml")
SHORT = ["duration=0.3", "outputs.playback=false"]
#: Past the sampler's random start (the start trial, then STARTUP_TRIALS random ones), so that
#: trials modelled on the history (TPE proper) are compared too.
TRIALS = STARTUP_TRIALS + 4
KEYS = ("controller.kp", "controller.kd", "controller.alpha")


def _search(out: Path, workers: int) -> tuple[list[tuple[Any, ...]], dict[str, Any] | None]:
    result = tune(SIM1, out, TRIALS, overrides=SHORT, workers=workers, seed=7, progress=False)
    trials = [(row["number"], *(row[k] for k in KEYS), row["value"]) for row in result.rows]
    return trials, result.best


@pytest.mark.slow
def test_the_same_seed_gives_the_same_trials_and_best_on_one_and_two_workers(
    tmp_path: Path,
) -> None:
    one, best_one = _search(tmp_path / "one", workers=1)
    two, best_two = _search(tmp_path / "two", workers=2)
    assert len(one) == TRIALS and all(value is not None for *_, value in one)
    assert two == one  # every trial's number, values and objective, in order
    assert best_one is not None and best_two is not None
    assert best_two["number"] == best_one["number"]
    assert best_two["value"] == best_one["value"]
    assert [best_two[k] for k in KEYS] == [best_one[k] for k in KEYS]


@pytest.mark.parametrize("batch", [0, -2, 1.5, True])
def test_a_batch_that_is_not_a_whole_number_of_at_least_one_is_refused(
    batch: Any, tmp_path: Path
) -> None:
    with pytest.raises(ConfigError, match=r"--batch must be a whole number of at least 1"):
        tune(SIM1, tmp_path, 2, overrides=SHORT, workers=1, batch=batch, progress=False)
    assert not list(tmp_path.iterdir())  # refused before anything was written
