"""The discrete-time loop: zero-order hold, timing checks, determinism, early stops."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import CONFIGS
from voltarm import ElectricArm
from voltarm.config import load_config
from voltarm.control import make_controller
from voltarm.errors import JointLimitError, TimingError
from voltarm.experiment import Experiment
from voltarm.plants import PinocchioArm
from voltarm.sim import SimResult, compute_substeps, compute_ticks, simulate
from voltarm.sim.controller import Controller as LoopController
from voltarm.sim.timing import MAX_PLANT_STEPS, MAX_SUBSTEPS
from voltarm.trajectories import Line


class RecordingArm(PinocchioArm):
    """The real plant (Pinocchio backend, whose derivative is a Python method), recording the
    input of every derivative evaluation."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.inputs: list[np.ndarray] = []

    def derivative_for_input(self, x: np.ndarray, u: np.ndarray, h_mean: float = 0.0) -> (
        np.ndarray
    ):  # fmt: skip
        self.inputs.append(np.array(u))
        return super().derivative_for_input(x, u, h_mean)


def _experiment(*overrides: str) -> Experiment:
    return Experiment.build(load_config(CONFIGS / "scara_sim2.yaml", list(overrides)))


def test_voltage_is_held_over_each_sampling_period() -> None:
    exp = _experiment("duration=0.05")
    arm = RecordingArm(exp.robot, exp.motors)
    res = simulate(
        arm, exp.controller, exp.trajectory, exp.disturbances,
        duration=0.05, sampling_period=1e-3, substeps=4, x0=exp.x0,
    )  # fmt: skip
    # 4 RK4 steps x 4 stages per tick; then, after the segment, the record's psi evaluates
    # the plant's derivative once per tick, at the tick's state and voltage (voltarm.sim.lumped)
    assert len(arm.inputs) == 50 * 16 + 50
    np.testing.assert_array_equal(np.array(arm.inputs[50 * 16 :]), res["v"] - res["phi"])
    inputs = np.array(arm.inputs[: 50 * 16]).reshape(50, 16, 3)
    for k in range(50):
        assert np.all(inputs[k] == inputs[k, 0]), f"input varies within period {k}"
        np.testing.assert_array_equal(inputs[k, 0], res["v"][k] - res["phi"][k])
    np.testing.assert_array_equal(res["v"], np.clip(res["v_cmd"], -40, 40))
    assert len(np.unique(inputs[:, 0], axis=0)) > 40  # it does change from period to period


def test_time_is_counted_in_ticks() -> None:
    exp = _experiment("duration=0.3")
    res = exp.run()
    np.testing.assert_array_equal(res.t, np.arange(300) * 1e-3)


def test_substep_must_divide_the_period() -> None:
    assert compute_substeps(1e-3, plant_step=2.5e-4) == 4
    assert compute_substeps(1e-3, substeps=7) == 7
    with pytest.raises(
        TimingError, match=r"plant step 0.0003 s does not divide the sampling period"
    ):
        compute_substeps(1e-3, plant_step=3e-4)
    with pytest.raises(TimingError, match="sampling period must be > 0"):
        compute_substeps(0.0, substeps=4)
    with pytest.raises(TimingError, match="not a whole number of sampling periods"):
        compute_ticks(1.0005, 1e-3)
    with pytest.raises(TimingError, match="does not divide"):
        _experiment("integration={method: rk4, step: 0.0003}")
    # a step is bounded as substeps are: at most MAX_SUBSTEPS per period
    assert compute_substeps(1.0, plant_step=1e-6) == MAX_SUBSTEPS
    with pytest.raises(TimingError, match=r"2e\+06 steps per sampling period .* more than the"):
        compute_substeps(1.0, plant_step=5e-7)


def test_simulate_refuses_a_controller_built_for_another_sampling_period() -> None:
    exp = _experiment("duration=0.05")
    assert isinstance(exp.controller, LoopController)  # voltarm.control's satisfy the protocol
    kind = exp.loaded.config.controller.type
    controller = make_controller(kind, exp.robot, exp.motors, 2e-3, exp.controller_params, exp.task)
    args: dict[str, Any] = dict(duration=0.05, sampling_period=1e-3, substeps=4, x0=exp.x0)
    with pytest.raises(TimingError) as info:
        simulate(exp.arm, controller, exp.trajectory, **args)
    assert str(info.value) == (
        "the controller's sampling period 0.002 s is not the loop's 0.001 s; build the "
        "controller for the run's sampling period"
    )
    simulate(exp.arm, exp.controller, exp.trajectory, **args)


def test_simulate_refuses_more_plant_steps_than_a_run_may_take() -> None:
    exp = _experiment("duration=0.05")
    steps = 12_000 * MAX_SUBSTEPS
    assert steps > MAX_PLANT_STEPS
    with pytest.raises(TimingError, match=rf"12000 ticks x {MAX_SUBSTEPS} RK4 substeps"):
        simulate(exp.arm, exp.controller, exp.trajectory, duration=12.0, sampling_period=1e-3,
                 substeps=MAX_SUBSTEPS, x0=exp.x0)  # fmt: skip


def test_same_config_twice_gives_identical_arrays(tmp_path: Path) -> None:
    a = _experiment("duration=0.5").run()
    b = _experiment("duration=0.5").run()
    a.save(tmp_path / "a.npz")
    b.save(tmp_path / "b.npz")
    ra, rb = SimResult.load(tmp_path / "a.npz"), SimResult.load(tmp_path / "b.npz")
    assert set(ra.signals) == set(rb.signals)
    for name in ra.signals:
        np.testing.assert_array_equal(ra[name], rb[name], err_msg=name)
    np.testing.assert_array_equal(ra.final_state, rb.final_state)


def test_every_signal_is_recorded() -> None:
    res = _experiment("duration=0.1").run()
    for name in ("q", "qd", "I", "X", "X_d", "e", "ed", "edd", "v_cmd", "v", "phi", "f", "ybar"):
        assert name in res and len(res[name]) == 100
    assert res["ybar"].shape == (100, 3, 8)
    np.testing.assert_allclose(res["e"], res["X_d"] - res["X"], atol=1e-15)


def test_leaving_the_joint_limits_stops_the_run_and_keeps_the_record() -> None:
    exp = _experiment("duration=2.0")
    # Drive the quill 0.3 m below its lower travel: z = 0.2 - q3 needs q3 = 0.5 > 0.4.
    x0 = exp.x0
    start = exp.robot.task_position(x0[:3])
    down = Line(start, start + np.array([0.0, 0.0, -0.3]), 1.0)
    with pytest.raises(
        JointLimitError, match=r"joint 'joint3' left its limits at t = .* s"
    ) as info:
        simulate(
            exp.arm, exp.controller, down, [],
            duration=2.0, sampling_period=1e-3, substeps=4, x0=x0,
        )  # fmt: skip
    partial = info.value.result
    assert isinstance(partial, SimResult)
    assert 0 < len(partial) < 2000
    assert partial.meta["status"] == "failed" and "joint3" in partial.meta["error"]
    assert partial["q"][-1, 2] <= 0.4 + 1e-9  # the last recorded tick is inside the limits
    assert partial.final_state[2] > 0.4  # the state that left them is the final state


def test_compiled_and_pinocchio_backends_simulate_the_same_run() -> None:
    exp = _experiment("duration=0.5")
    runs = {}
    for backend in ("compiled", "pinocchio"):
        arm = ElectricArm(exp.robot, exp.motors, backend=backend)
        runs[backend] = simulate(
            arm, exp.controller, exp.trajectory, exp.disturbances,
            duration=0.5, sampling_period=1e-3, substeps=4, x0=exp.x0,
        )  # fmt: skip
    for name in ("q", "qd", "I", "v"):
        np.testing.assert_allclose(
            runs["compiled"][name], runs["pinocchio"][name], rtol=1e-9, atol=1e-11, err_msg=name
        )
