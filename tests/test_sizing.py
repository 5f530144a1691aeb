"""``voltarm size``: the path's torques against the SCARA's closed form, the motor's voltage and
current written out, the choice's rules, the table, and an arm the default motors cannot hold
that tracks with the sized ones."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import scara_closed_form as cf
from cli_helpers import main_of
from conftest import CONFIGS
from voltarm import MotorBank
from voltarm.actuators.datasheet import load_datasheet
from voltarm.config import load_config
from voltarm.errors import ConfigError, JointLimitError
from voltarm.experiment import Experiment
from voltarm.sizing import STEP, demand, evaluate, gears, size


def _sim1(*overrides: str) -> Experiment:
    return Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=6", *overrides]))


def test_the_path_s_torques_are_the_scara_s_closed_form() -> None:
    exp = _sim1()
    d = demand(exp)
    assert d.t[1] - d.t[0] == pytest.approx(STEP) and d.t[-1] == pytest.approx(6.0)
    for k in range(5, len(d.t) - 5, 97):
        q, qd, qdd = d.q[k], d.qd[k], d.qdd[k]
        X = cf.position(q)
        np.testing.assert_allclose(X, exp.trajectory(d.t[k])[0], atol=1e-6)
        expected = cf.mass_matrix(q) @ qdd + cf.coriolis(q, qd) + cf.gravity(q)
        np.testing.assert_allclose(d.tau[k], expected, rtol=1e-9, atol=1e-9)
        # the velocities are the path's: J qd = V_d, to the central differences' error
        np.testing.assert_allclose(cf.jacobian(q) @ qd, exp.trajectory(d.t[k])[1], atol=1e-5)


def test_an_option_s_current_voltage_and_temperature_written_out() -> None:
    exp = _sim1()
    d = demand(exp)
    sheet = load_datasheet("brushed_40mm_48v")
    j, r = 0, 1.0 / 50
    o = evaluate("brushed_40mm_48v", sheet, r, "50:1", d, j, margin=0.2)
    km, kb, R, L, J, B = (
        0.0603,
        60 / (2 * math.pi * 158),
        1.16,
        0.33e-3,
        1.34e-5,
        sheet.model()["B"],
    )
    i = (J * d.qdd[:, j] / r + B * d.qd[:, j] / r + r * d.tau[:, j]) / km
    rms = math.sqrt(float(np.mean(i**2)))
    # the steady temperature of the RMS current, R(T) = R (1 + 0.0039 (T - 25)), 6.3 K/W
    T = 25.0
    for _ in range(200):
        T = 25.0 + 6.3 * R * (1 + 0.0039 * (T - 25.0)) * rms**2
    hot = R * (1 + 0.0039 * (T - 25.0))
    v = hot * i + L * np.gradient(i, STEP) + kb * d.qd[:, j] / r
    assert o.rms_i == pytest.approx(rms, rel=1e-12)
    assert o.peak_i == pytest.approx(float(np.max(np.abs(i))), rel=1e-12)
    assert o.temperature == pytest.approx(T, rel=1e-9)
    assert o.peak_v == pytest.approx(float(np.max(np.abs(v))), rel=1e-9)
    used = max(o.peak_v / 48.0, rms / 3.44, (T - 25.0) / (155.0 - 25.0))
    assert o.spare == pytest.approx(1 - used, rel=1e-9) and o.feasible == (o.spare >= 0.2)


def test_the_choice_takes_the_smallest_motor_and_its_least_reduction() -> None:
    exp = _sim1()
    chosen = size(exp, margin=0.2)
    d = demand(exp)
    for j, o in enumerate(chosen):
        assert o.feasible and o.spare >= 0.2
        sheet = load_datasheet(o.motor)
        prismatic = exp.robot.joints[j].kind == "prismatic"
        options = [evaluate(o.motor, sheet, r, label, d, j, 0.2) for r, label in gears(prismatic)]
        assert o.r == max(x.r for x in options if x.feasible)
    with pytest.raises(ConfigError, match=r"no motor of the catalogue drives joint 'joint\d'.*"
                       r"99 % to spare; the best, .* leaves"):  # fmt: skip
        size(exp, margin=0.99)


def test_voltarm_size_prints_the_table_and_writes_a_motor_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sized.yaml"
    code, text, err = main_of(capsys, "size", str(CONFIGS / "scara_sim1.yaml"), "--set",
                              "duration=6", "--out", str(out))  # fmt: skip
    assert code == 0, err
    assert "joint1" in text and "spare" in text and "as catalogue motors: motors: {motor: [" in text
    bank = MotorBank.from_yaml(out, ["joint1", "joint2", "joint3"])
    assert bank.v_max.tolist() == [12.0] * 3 and bank.R.tolist() == [2.15] * 3
    code, _, err = main_of(capsys, "size", str(CONFIGS / "scara_sim1.yaml"), "--margin", "1.5")
    assert code != 0 and "--margin: 1.5" in err


@pytest.mark.slow
def test_an_arm_that_sags_with_the_default_motors_tracks_with_the_sized_ones(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pr2 = ["robot.name=pr2_left", "duration=6"]
    with pytest.raises(JointLimitError, match="l_elbow_flex_joint"):
        Experiment.build(load_config(CONFIGS / "any_arm.yaml", pr2)).run()
    out = tmp_path / "pr2.yaml"
    sets = [arg for s in pr2 for arg in ("--set", s)]
    code, _, err = main_of(capsys, "size", str(CONFIGS / "any_arm.yaml"), *sets, "--out", str(out))
    assert code == 0, err
    res = Experiment.build(load_config(CONFIGS / "any_arm.yaml", [*pr2, f"motors={out}"])).run()
    assert res.completed
    from voltarm.analysis.metrics import summary

    out_summary = summary(res)
    assert out_summary["status"] == "completed"
    assert out_summary["tracking_rms_last_half_m"] < 1e-4  # [m]
