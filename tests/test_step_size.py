"""The plant's RK4 step chosen from the plant (``integration.substeps: auto``), an unstable one
refused, and the chosen step against a 25 times finer one on a small coreless motor.

Truth: RK4's amplification polynomial and its stability bound on the real axis (2.7853, e.g.
Hairer and Wanner, *Solving ODEs II*, sec. IV.2), the armature's closed-form mode ``-R/L``, and a
25 times finer integration of the same closed loop.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from voltarm import ElectricArm, MotorBank, Robot
from voltarm.config import load_config
from voltarm.errors import ConfigError, SimulationError
from voltarm.experiment import Experiment
from voltarm.sim import simulate
from voltarm.sim.step_size import ACCURACY, RK4_REAL_BOUND, choose_step, rk4_gain

#: A light horizontal two-link arm, such as a small coreless motor drives.
PLANAR_URDF = """<robot name="planar2">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="2" velocity="3"/></joint>
  <link name="l1"><inertial><origin xyz="0.075 0 0"/><mass value="0.2"/>
    <inertia ixx="1e-5" iyy="4e-4" izz="4e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.15 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="2" velocity="3"/></joint>
  <link name="l2"><inertial><origin xyz="0.06 0 0"/><mass value="0.1"/>
    <inertia ixx="5e-6" iyy="1.5e-4" izz="1.5e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip" type="fixed"><parent link="l2"/><child link="tool"/>
    <origin xyz="0.12 0 0"/></joint>
  <link name="tool"/>
</robot>
"""

#: A 12 V coreless motor behind 1:100 gears: L/R = 0.3 mH / 9 ohm = 33 us.
CORELESS = {"R": 9.0, "L": 0.3e-3, "Kb": 0.0137, "Km": 0.0137, "J": 1.0e-6, "B": 1.0e-6,
            "r": 0.01, "v_max": 12.0}  # fmt: skip


@pytest.fixture(scope="module")
def planar(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("planar")
    (folder / "planar2.urdf").write_text(PLANAR_URDF)
    config = {
        "name": "coreless",
        "robot": {"urdf": "planar2.urdf", "end_effector": "tool"},
        "motors": CORELESS,
        "task": {"type": "position", "axes": "xy"},
        "controller": {"type": "fuzzy_task_space", "gains": "auto", "jacobian_scale": 0.8},
        "trajectory": {"type": "circle", "relative": True, "center": [0, 0, 0],
                       "radius": 0.03, "period": 3.0},
        "duration": 3.0,
        "sampling_period": 0.001,
        "outputs": {"figures": False, "playback": False},
    }  # fmt: skip
    (folder / "coreless.yaml").write_text(yaml.safe_dump(config))
    return folder / "coreless.yaml"


def test_rk4_gain_is_the_taylor_polynomial_and_its_bound() -> None:
    z = np.array([-0.5, -1.0, 0.3j, -2.0 + 1.0j])
    expected = np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
    np.testing.assert_allclose(rk4_gain(z), expected, rtol=1e-15)
    assert rk4_gain(-RK4_REAL_BOUND) == pytest.approx(1.0, abs=1e-12)
    assert rk4_gain(-RK4_REAL_BOUND * 0.999) < 1.0 < rk4_gain(-RK4_REAL_BOUND * 1.001)


def test_auto_takes_the_armature_mode_and_refuses_nothing_it_could_run(planar: Path) -> None:
    exp = Experiment.build(load_config(planar))
    step = exp.step
    assert step is not None and step.auto
    tau_e = CORELESS["L"] / CORELESS["R"]
    assert step.rate == pytest.approx(1.0 / tau_e, rel=1e-6)  # the circuit's -R/L
    assert step.entry == "I"
    assert step.z <= ACCURACY * (1 + 1e-12)
    assert step.rate * 1e-3 / (step.substeps - 1) > ACCURACY  # the fewest that do
    assert exp.substeps == step.substeps == 60
    # the smallest stable count puts the mode just inside the real-axis bound
    assert 1e-3 / step.smallest_stable / tau_e <= RK4_REAL_BOUND
    assert 1e-3 / (step.smallest_stable - 1) / tau_e > RK4_REAL_BOUND
    assert exp.resolved_config()["integration"]["substeps"] == 60
    report = exp.check()
    assert report is not None
    assert any(n.startswith("integrator: RK4, 60 steps") for n in report.notes)


@pytest.mark.slow
def test_an_unstable_configured_step_is_refused_before_the_run(
    planar: Path, tmp_path: Path
) -> None:
    with pytest.raises(ConfigError) as info:
        Experiment.build(load_config(planar, ["integration.substeps=4"]))
    message = str(info.value)
    assert "integration.substeps: 4 RK4 steps" in message
    assert "joint 'j1' has L/R = 33.33 us" in message
    assert "the smallest stable value is substeps: 11" in message
    Experiment.build(load_config(planar, ["integration.substeps=11"]))  # accepted
    run = subprocess.run(
        [sys.executable, "-m", "voltarm.cli", "run", str(planar), "--out", str(tmp_path),
         "--set", "integration.substeps=4"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0 and "smallest stable value" in run.stderr
    assert not any(tmp_path.iterdir())  # nothing written


def test_an_explicit_step_that_rk4_cannot_take_was_the_blow_up(planar: Path) -> None:
    # what the refusal prevents: the configured 4 substeps on the bare plant go non-finite
    # within a few ticks, whatever the gains
    exp = Experiment.build(load_config(planar))
    with pytest.raises(SimulationError, match="non-finite"):
        simulate(exp.arm, exp.controller, exp.trajectory, duration=0.05, sampling_period=1e-3,
                 substeps=4, x0=exp.x0, check_joint_limits=False)  # fmt: skip


@pytest.mark.slow
def test_the_auto_step_against_a_25_times_finer_one(planar: Path) -> None:
    exp = Experiment.build(load_config(planar))
    args: dict[str, Any] = dict(duration=3.0, sampling_period=1e-3, x0=exp.x0)
    auto = simulate(exp.arm, exp.controller, exp.trajectory, substeps=exp.substeps, **args)
    fine = simulate(exp.arm, exp.controller, exp.trajectory, substeps=25 * exp.substeps, **args)
    assert auto.meta["status"] == fine.meta["status"] == "completed"
    assert float(np.max(np.abs(auto["q"] - fine["q"]))) < 1e-4  # [rad], over 3 s
    assert float(np.max(np.linalg.norm(fine["e"], axis=1)[1500:])) < 1e-3  # it tracks


def test_choose_step_sees_friction_modes_the_armature_does_not() -> None:
    # a stiff smoothed Coulomb friction is a mechanical mode faster than the circuit
    robot = Robot.from_urdf(str(Path(__file__).parents[1] / "robots/scara/scara.urdf"), "tool0",
                            {"joint4": 0.0})  # fmt: skip
    motors = MotorBank.from_yaml(Path(__file__).parents[1] / "robots/scara/motors.yaml",
                                 robot.joint_names)  # fmt: skip
    bare = ElectricArm(robot, motors)
    rough = ElectricArm(robot, motors, coulomb=np.array([0.0, 0.0, 200.0]))
    x0 = bare.initial_state(np.array([0.3, 1.2, 0.2]))
    tau = np.asarray(motors.L) / np.asarray(motors.R)
    plain = choose_step(bare, x0, 1e-3, None, robot.joint_names, tau)
    stiff = choose_step(rough, x0, 1e-3, None, robot.joint_names, tau)
    assert plain.rate == pytest.approx(1.0 / tau[0], rel=1e-3)
    assert stiff.rate > 10 * plain.rate and stiff.joint == "joint3" and stiff.entry == "qd"
    assert stiff.substeps > plain.substeps
