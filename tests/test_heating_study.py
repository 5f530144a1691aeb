"""The heating study (issue 21, item 7): the shipped specs, and the figure a compare draws from
runs whose windings heat, read back from its axes against the record and R(T) written out."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest

from voltarm.analysis.heating import hottest_joint, plot_heating, resistance_ratio
from voltarm.config import load_config
from voltarm.experiment import Experiment
from voltarm.studies.spec import CompareSpec, read_spec

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "scara_heating.yaml"


def test_the_shipped_heating_study_is_five_minutes_of_heating_windings() -> None:
    loaded = load_config(CONFIG)
    thermal = loaded.config.motors.thermal  # type: ignore[union-attr]
    assert loaded.config.duration == 300.0 and thermal is not None
    assert thermal.resistance == 40.0 and thermal.timeconst == 60.0
    spec = read_spec(ROOT / "configs" / "compare_scara_heating.yaml", CompareSpec)
    assert set(spec.variants) == {"paper_fuzzy", "no_adaptation", "computed_voltage"}


@pytest.mark.slow
def test_the_heating_figure_draws_the_hottest_winding_and_its_resistance(tmp_path: Path) -> None:
    loaded = load_config(CONFIG, ["duration=3.0"])
    result = Experiment.build(loaded).run()
    joint = hottest_joint({"a": result})
    assert joint == 2  # the prismatic joint holds the tool against gravity
    written = plot_heating({"paper": result}, tmp_path / "heating.png")
    assert written.stat().st_size > 10_000
    # R(T) written out from the config's thermal keys, not the figure's metadata
    T = result["temperature"]
    expected = 1.0 + 0.0039 * (T - 25.0)
    assert np.allclose(resistance_ratio(result), expected, rtol=0, atol=1e-15)
    assert T[-1, 2] > T[0, 2] + 0.5  # three seconds of holding heat the winding
