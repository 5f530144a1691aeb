"""uncertainty.py: the ranges of the plant's uncertainty, stated once, refuse the same values
with the same message whether they come from a config file or from a Python caller."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from conftest import CONFIGS
from voltarm.config import load_config
from voltarm.errors import ConfigError
from voltarm.robot import Robot
from voltarm.uncertainty import Sensor, perturbed_rigid_body

SIM1 = CONFIGS / "scara_sim1.yaml"

#: (key under uncertainty, a value out of its range, what the schema and the function say)
CASES = [
    ("payload_mass", -1.0, "Input should be greater than or equal to 0"),
    ("link_mass_scale", 0.0, "Input should be greater than 0"),
    ("link_mass_scale", -2.0, "Input should be greater than 0"),
    ("sensor.noise_q", -0.001, "Input should be greater than or equal to 0"),
    ("sensor.noise_qd", -0.5, "Input should be greater than or equal to 0"),
    ("sensor.quantization", -1.0, "Input should be greater than or equal to 0"),
    ("sensor.delay_ticks", -1, "Input should be greater than or equal to 0"),
    ("sensor.delay_ticks", 1.5, "Input should be a valid integer"),
]


def _python_call(scara: Robot, key: str, value: Any) -> Callable[[], object]:
    if key == "payload_mass":
        return lambda: perturbed_rigid_body(scara, payload_mass=value)
    if key == "link_mass_scale":
        return lambda: perturbed_rigid_body(scara, link_mass_scale=value)
    name = key.removeprefix("sensor.")
    return lambda: Sensor(scara.nv, **{name: value})


@pytest.mark.parametrize(("key", "value", "message"), CASES)
def test_a_value_out_of_range_is_refused_alike_from_yaml_and_python(
    scara: Robot, key: str, value: Any, message: str
) -> None:
    expected = f"uncertainty.{key}: {message}"
    with pytest.raises(ConfigError) as from_yaml:
        load_config(SIM1, [f"uncertainty.{key}={value!r}"])
    with pytest.raises(ConfigError) as from_python:
        _python_call(scara, key, value)()
    assert expected in str(from_yaml.value), from_yaml.value
    assert str(from_python.value).startswith(expected), from_python.value
    # the same rule gives the same words: the file's message ends with the Python caller's
    assert str(from_yaml.value).endswith(str(from_python.value)), (from_yaml.value,
                                                                   from_python.value)  # fmt: skip


def test_values_in_range_pass_both_ways(scara: Robot) -> None:
    sets = ["uncertainty.payload_mass=0.0", "uncertainty.link_mass_scale=1e-3",
            "uncertainty.sensor={noise_q: 0.0, noise_qd: 1.0e-3, quantization: 0.0, "
            "delay_ticks: 0}"]  # fmt: skip
    loaded = load_config(SIM1, sets)
    assert loaded.config.uncertainty.link_mass_scale == 1e-3
    model = perturbed_rigid_body(scara, payload_mass=0.0, link_mass_scale=1e-3)
    assert model.inertias[1].mass == pytest.approx(scara.model.inertias[1].mass * 1e-3)
    assert not Sensor(scara.nv, noise_qd=1e-3).ideal and Sensor(scara.nv).ideal
