"""Values the configuration refuses: non-finite and boolean numbers wherever a number is read,
and impossible inertials in a URDF, named with their link; the controller options that must keep
working."""

from __future__ import annotations

from pathlib import Path

import pytest

from cli_helpers import (
    SCARA,
    urdf_with,
)
from conftest import SCARA_URDF
from voltarm.config import load_config
from voltarm.errors import MalformedURDFError


@pytest.mark.parametrize(
    "assignment",
    [
        "controller.kp=.inf", "controller.kd=.inf", "controller.jacobian_scale=.inf",
        "controller.initial_consequents=.inf", "controller.voltage_scale=.inf",
        "controller.voltage_scale=[[1, 0, 0], [0, .inf, 0], [0, 0, 1]]",
        "controller.null_space={gain: 1.0, damping: .inf}", "controller.kp=.nan",
        "disturbance=[{type: sine, amplitude: .inf, frequency: 1.0}]",
        "disturbance=[{type: sine, amplitude: 1.0, frequency: .inf}]",
        "uncertainty.payload_mass=.inf", "uncertainty.sensor.noise_q=.inf",
        "trajectory.period=.inf", "sampling_period=true", "duration=true",
        "controller.alpha=false",
    ],
)  # fmt: skip
def test_non_finite_and_boolean_numbers_refused(assignment: str) -> None:
    from voltarm.errors import ConfigError

    with pytest.raises(ConfigError, match=r"finite|a boolean"):
        load_config(SCARA, [assignment])


def test_new_controller_options_still_work() -> None:
    for sets in (["controller.gains=auto"], ["controller.voltage_scale=model"],
                 ["controller.voltage_scale=[1.0, 2.0, 3.0]"],
                 ["controller.null_space={gain: 2.0, damping: 1.0}"]):  # fmt: skip
        load_config(SCARA, sets)


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ('<mass value="10.0"/>', '<mass value="-1.0"/>', "mass -1 kg"),
        ('ixx="0.0"', 'ixx="-1.0"', "not positive semi-definite"),
    ],
)
def test_impossible_inertials_refused_with_the_link(
    tmp_path: Path, old: str, new: str, needle: str
) -> None:
    from voltarm.robot import Robot

    text = SCARA_URDF.read_text()
    if old not in text:
        pytest.skip(f"{old} not in the SCARA description")
    urdf = urdf_with(tmp_path, old, new)
    with pytest.raises(MalformedURDFError, match=needle) as info:
        Robot.from_urdf(urdf, "tool0", {"joint4": 0.0})
    assert "link 'link" in str(info.value)


def test_a_controller_type_given_with_set_replaces_the_section() -> None:
    """``--set controller.type=task_pd`` on the paper's config: the fuzzy controller's keys
    (alpha, membership, ...) go, as in a compare variant; keys of the same list stay."""
    from voltarm.control.task_pd import TaskPDParams

    loaded = load_config(SCARA, ["controller.type=task_pd"])
    assert isinstance(loaded.controller, TaskPDParams)
    assert loaded.raw["controller"] == {"type": "task_pd"}
    assert loaded.controller.jacobian_scale == 1.0  # the file's 0.8 was the fuzzy section's
    loaded = load_config(SCARA, ["controller.jacobian_scale=0.8", "controller.type=task_pd"])
    assert loaded.raw["controller"] == {"type": "task_pd", "jacobian_scale": 0.8}
    # the file's own type keeps the file's section
    same = load_config(SCARA, ["controller.type=fuzzy_task_space"])
    assert same.raw["controller"] == load_config(SCARA).raw["controller"] | {
        "type": "fuzzy_task_space"
    }
