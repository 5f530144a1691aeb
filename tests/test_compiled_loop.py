"""The compiled closed loop against the Python loop: the same record, the same stops, the same
messages, and the callbacks between its chunks.

Three ways to run one experiment: a numpy evaluation of the law in the Python loop (the
reference, ``tests/reference_laws.py``, with Pinocchio's kinematics), the compiled tick in the
Python loop, and the compiled tick in the compiled loop.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from conftest import CONFIGS
from reference_laws import FuzzyReference
from voltarm.config import load_config
from voltarm.control import FuzzyTaskSpaceController, FuzzyTaskSpaceParams
from voltarm.errors import (
    JointLimitError,
    NonFiniteStateError,
    NonFiniteVoltageError,
    SimulationError,
    SingularityError,
)
from voltarm.experiment import Experiment
from voltarm.sim import SimResult, simulate
from voltarm.trajectories import Line

SIGNALS = ("q", "qd", "I", "v_cmd", "v", "X", "e", "ed", "edd", "s", "f", "ybar", "sigma_min")


def _runs(exp: Experiment, **kwargs: Any) -> dict[str, SimResult | SimulationError]:
    """The experiment three ways; a run that stops gives its exception."""
    cfg = exp.loaded.config
    params = exp.loaded.controller
    assert isinstance(params, FuzzyTaskSpaceParams)
    out: dict[str, SimResult | SimulationError] = {}
    for label, compiled_tick, compiled_loop in (
        ("python", False, False), ("tick", True, False), ("loop", True, True),
    ):  # fmt: skip
        cls = FuzzyTaskSpaceController if compiled_tick else FuzzyReference
        ctrl = cls(
            exp.robot, exp.motors, cfg.sampling_period, params, exp.task, compiled=compiled_tick,
        )  # fmt: skip
        assert ctrl.compiled == compiled_tick
        args: dict[str, Any] = dict(
            duration=cfg.duration, sampling_period=cfg.sampling_period, substeps=exp.substeps,
            x0=exp.x0, singular_value_min=cfg.monitor.singular_value_min,
            compiled=compiled_loop,
        )  # fmt: skip
        args.update(kwargs)
        try:
            out[label] = simulate(exp.arm, ctrl, exp.trajectory, exp.disturbances, **args)
        except SimulationError as exc:
            out[label] = exc
    return out


def _compare(a: SimResult, b: SimResult, rtol: float, atol: float) -> None:
    assert len(a) == len(b)
    for name in SIGNALS:
        np.testing.assert_allclose(a[name], b[name], rtol=rtol, atol=atol, err_msg=name)
    np.testing.assert_allclose(a.final_state, b.final_state, rtol=rtol, atol=atol)


@pytest.mark.slow
@pytest.mark.parametrize(
    "config, overrides",
    [
        ("scara_sim2.yaml", []),  # exact inverse, task premise, disturbance
        ("ur5_circle.yaml", []),  # damped least squares, joint premise, null space
        ("scara_sim1.yaml", ["task={type: position, axes: xy}", "controller.alpha=0.01"]),
    ],
)
def test_the_three_paths_give_the_same_run(config: str, overrides: list[str]) -> None:
    exp = Experiment.build(load_config(CONFIGS / config, ["duration=0.4", *overrides]))
    runs = _runs(exp)
    python, tick, loop = runs["python"], runs["tick"], runs["loop"]
    assert isinstance(python, SimResult) and isinstance(tick, SimResult)
    assert isinstance(loop, SimResult)
    assert python.meta["loop"] == tick.meta["loop"] == "python"
    assert loop.meta["loop"] == "compiled"
    _compare(tick, python, rtol=1e-8, atol=1e-10)  # numpy/LAPACK vs the compiled tick
    _compare(loop, tick, rtol=1e-13, atol=1e-15)  # the same kernels, two loops


def _same_failure(runs: dict[str, SimResult | SimulationError], kind: type) -> SimResult:
    for label, exc in runs.items():
        assert isinstance(exc, kind), f"{label}: {exc!r}"
    tick, loop = runs["tick"], runs["loop"]
    assert isinstance(tick, SimulationError) and isinstance(loop, SimulationError)
    assert str(loop) == str(tick)
    assert loop.result is not None and tick.result is not None
    assert loop.result.meta["status"] == "failed" and loop.result.meta["error"] == str(loop)
    _compare(loop.result, tick.result, rtol=1e-13, atol=1e-15)
    return loop.result


def test_a_joint_limit_stops_both_loops_at_the_same_tick() -> None:
    exp = Experiment.build(load_config(CONFIGS / "scara_sim2.yaml", ["duration=2.0"]))
    start = exp.robot.task_position(exp.x0[:3])
    exp.trajectory = Line(start, start + np.array([0.0, 0.0, -0.3]), 1.0)  # quill past 0.4 m
    partial = _same_failure(_runs(exp), JointLimitError)
    assert 0 < len(partial) < 2000
    assert partial["q"][-1, 2] <= 0.4 + 1e-9 < partial.final_state[2]


def test_an_unstable_integration_stops_both_loops_with_a_non_finite_state() -> None:
    # L / 1e6 makes the current's time constant 3 ns, far below the 0.25 ms RK4 step: an
    # experiment refuses it before the run (voltarm.sim.step_size, tests/test_step_size.py), so
    # the plant is swapped in after the build to see what the loops do with it.
    from voltarm.plants import ElectricArm
    from voltarm.uncertainty import perturbed_motors

    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=0.1"]))
    exp.arm = ElectricArm(exp.robot, perturbed_motors(exp.motors, {"L": 1e-6}))
    partial = _same_failure(_runs(exp), NonFiniteStateError)
    assert "the plant state became non-finite at t = " in partial.meta["error"]
    assert "q[joint1]" in partial.meta["error"]  # every entry, listed by name
    assert not np.isfinite(partial.final_state).all() and np.isfinite(partial["I"]).all()


@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_a_diverging_estimator_stops_both_loops_with_a_non_finite_voltage() -> None:
    # alpha = 1e306 is beyond what a config may give (voltarm.validation.MAGNITUDE_MAX): set
    # past the validation, on the parameters, to drive the estimator to overflow
    loaded = load_config(CONFIGS / "scara_sim1.yaml", ["duration=1.0"])
    params = loaded.controller.model_copy(update={"alpha": 1e306})
    exp = Experiment.build(dataclasses.replace(loaded, controller=params))
    partial = _same_failure(_runs(exp), NonFiniteVoltageError)  # a NonFiniteStateError too
    assert "voltage became non-finite" in partial.meta["error"]
    assert not np.isfinite(partial["v_cmd"][-1]).all()
    assert np.isfinite(partial["v_cmd"][:-1]).all() and np.isfinite(partial.final_state).all()


def test_the_singularity_monitor_stops_both_loops() -> None:
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=4.0"]))
    # Along the first lap sigma_min falls from 0.35 at t = 0 to 0.23 at t = 3.7 s; a limit of
    # 0.3 (passed to the loop, past the check before the run) stops the run on the way.
    sigma = exp.run()["sigma_min"]
    partial = _same_failure(_runs(exp, singular_value_min=0.3), SingularityError)
    k = int(np.argmax(sigma < 0.3))
    assert 1000 < k < 3700
    assert len(partial) == k + 1 and partial["sigma_min"][-1] < 0.3 <= partial["sigma_min"][-2]
    assert "monitor.singular_value_min" in partial.meta["error"]


def test_callbacks_run_between_the_chunks() -> None:
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=0.5"]))
    done: list[tuple[int, int]] = []
    ticks: list[tuple[int, float, np.ndarray]] = []
    res = exp.run(
        progress=lambda k, total: done.append((k, total)),
        on_tick=lambda k, t, q, x_d: ticks.append((k, t, q.copy())),
        on_tick_every=40,
    )
    assert res.meta["loop"] == "compiled"
    assert [k for k, _ in done] == [250, 500, 500] and {t for _, t in done} == {500}
    assert [k for k, _, _ in ticks] == [39 + 40 * i for i in range(12)] + [499]
    for k, t, q in ticks[:-1]:  # q after tick k is the state recorded at tick k + 1
        assert t == pytest.approx(k * 1e-3)
        np.testing.assert_array_equal(q, res["q"][k + 1])
    np.testing.assert_array_equal(ticks[-1][2], res.final_state[:3])


def test_sensors_and_baselines_take_the_compiled_loop() -> None:
    overrides = ["duration=0.1", "uncertainty.sensor.delay_ticks=1"]
    sensor = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", overrides))
    assert sensor.run().meta["loop"] == "compiled"
    baseline = Experiment.build(
        load_config(CONFIGS / "scara_sim1.yaml", ["duration=0.1", "controller={type: task_pd}"])
    )
    assert baseline.run().meta["loop"] == "compiled"
