"""The paper's two simulations at full length (12 s each) against its stated behaviour:
voltages below 40 V after the start, tracking error well under a millimetre in the second lap,
and far larger error with adaptation switched off (docs/scara.md#simulations)."""

from __future__ import annotations

from typing import Any

import pytest

from conftest import CONFIGS
from voltarm.analysis import summary
from voltarm.config import load_config
from voltarm.experiment import Experiment


def _metrics(name: str) -> dict[str, Any]:
    result = Experiment.build(load_config(CONFIGS / f"{name}.yaml")).run()
    assert result.completed
    return summary(result)


@pytest.fixture(scope="module")
def sim1() -> dict[str, Any]:
    return _metrics("scara_sim1")


def test_simulation1(sim1: dict[str, Any]) -> None:
    assert sim1["steps"] == 12000
    assert sim1["voltage_max_abs_after_100ms_v"] < 40.0
    assert sim1["saturation_fraction"] == 0.0
    assert sim1["tracking_max_last_half_m"] < 0.5e-3  # well under a millimetre, second lap


def test_simulation1_without_adaptation_is_ten_times_worse(sim1: dict[str, Any]) -> None:
    frozen = _metrics("scara_sim1_no_adaptation")
    assert frozen["tracking_rms_last_half_m"] > 10 * sim1["tracking_rms_last_half_m"]


def test_simulation2_rejects_the_pulse_disturbance() -> None:
    sim2 = _metrics("scara_sim2")
    assert sim2["voltage_max_abs_after_100ms_v"] < 40.0
    assert sim2["tracking_max_last_half_m"] < 1e-3
