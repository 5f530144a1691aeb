"""The record of a run: long runs decimated to a bounded record (or refused when the user's
``record_every`` would not fit), a segmented and decimated loop equal to the whole one, and each
segment's noise new noise."""

from __future__ import annotations

import numpy as np
import pytest

from cli_helpers import (
    SCARA,
)
from voltarm.config import load_config
from voltarm.experiment import RECORD_BUDGET_BYTES, Experiment
from voltarm.sim import SimResult, simulate
from voltarm.sim.loop import SEGMENT_TICKS


def test_long_runs_are_decimated_to_a_bounded_record() -> None:
    exp = Experiment.build(load_config(SCARA, ["duration=3600"]))
    every, kept, full = exp.record_plan()
    assert full > RECORD_BUDGET_BYTES and every > 1 and kept <= RECORD_BUDGET_BYTES
    exp = Experiment.build(load_config(SCARA, ["duration=3600", "outputs.record_every=1",
                                               "sampling_period=0.0001"]))  # fmt: skip
    from voltarm.errors import ConfigError

    with pytest.raises(ConfigError, match="record would take"):
        exp.record_plan()


@pytest.mark.parametrize("compiled", [True, False])
def test_segmented_and_decimated_loop_matches_the_whole(compiled: bool) -> None:
    exp = Experiment.build(load_config(SCARA, ["duration=0.3"]))

    def run(segment_ticks: int = SEGMENT_TICKS, record_every: int = 1) -> SimResult:
        return simulate(exp.arm, exp.controller, exp.trajectory, exp.disturbances,
                        duration=0.3, sampling_period=0.001, substeps=exp.substeps, x0=exp.x0,
                        compiled=compiled, segment_ticks=segment_ticks,
                        record_every=record_every)  # fmt: skip

    whole = run()
    parts = run(segment_ticks=37, record_every=7)
    assert len(parts) == 43 and parts.meta["ticks"] == 300
    np.testing.assert_allclose(parts.t, whole.t[::7])
    for name in ("q", "v", "v_cmd", "X_d"):
        np.testing.assert_allclose(parts[name], whole[name][::7], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(parts.final_state, whole.final_state, rtol=1e-12, atol=1e-12)


def test_noise_of_later_segments_is_new_noise() -> None:
    from voltarm.disturbances import Noise

    noise = Noise(2, 1.0, seed=3)
    first = noise.sample(np.arange(0, 100) * 1e-3)
    later = noise.sample(np.arange(100, 200) * 1e-3)
    assert not np.allclose(first, later)
    np.testing.assert_array_equal(first, Noise(2, 1.0, seed=3).sample(np.arange(0, 100) * 1e-3))
