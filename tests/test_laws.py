"""Every control law written once (in its controller's module of :mod:`voltarm.control`)
against a numpy evaluation of its documented equations (``tests/reference_laws.py``): the
baselines and the paper's controller on position and pose tasks, with and without an imperfect
sensor, four ways (the numpy reference in the Python loop, the compiled law on Pinocchio's
kinematics, the compiled tick in the Python loop, the compiled loop); the
sensor against a plain evaluation of its model; the kernels' SO(3) log, inverse dynamics and bias
acceleration against Pinocchio; every shipped configuration on the compiled loop."""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from conftest import CONFIGS
from reference_laws import REFERENCES
from voltarm.config import load_config
from voltarm.control.common import TaskController
from voltarm.experiment import Experiment
from voltarm.kernels.dynamics import bias_acceleration, rnea
from voltarm.kernels.task import log3
from voltarm.kernels.tree import KinematicTree
from voltarm.sim import SimResult, simulate
from voltarm.study import CompareSpec, read_spec
from voltarm.uncertainty import Sensor

SENSOR = [
    "uncertainty.sensor.noise_q=1e-5", "uncertainty.sensor.noise_qd=1e-3",
    "uncertainty.sensor.quantization=1e-5", "uncertainty.sensor.delay_ticks=2",
]  # fmt: skip
UNCERTAIN = ["uncertainty.payload_mass=1.0", "uncertainty.motor_scale={R: 1.2, Km: 1.2}"]


def _three_ways(exp: Experiment) -> dict[str, SimResult]:
    cfg = exp.loaded.config
    assert isinstance(exp.controller, TaskController)
    out = {}
    for label, tick, loop in (("numpy", False, False), ("pinocchio", False, False),
                              ("tick", True, False), ("loop", True, True)):  # fmt: skip
        cls: Any = type(exp.controller)
        if label == "numpy":
            cls = REFERENCES[cls]
        ctrl = cls(exp.robot, exp.motors, cfg.sampling_period, exp.controller.params, exp.task,
                   compiled=tick)  # fmt: skip
        assert ctrl.compiled == tick
        out[label] = simulate(
            exp.arm, ctrl, exp.trajectory, exp.disturbances, duration=cfg.duration,
            sampling_period=cfg.sampling_period, substeps=exp.substeps, x0=exp.x0,
            singular_value_min=cfg.monitor.singular_value_min, compiled=loop, sensor=exp.sensor,
        )  # fmt: skip
    assert out["loop"].meta["loop"] == "compiled" and out["tick"].meta["loop"] == "python"
    return out


def _compare(a: SimResult, b: SimResult, rtol: float, atol: float) -> None:
    assert len(a) == len(b) and set(a.signals) == set(b.signals)
    for name in a.signals:
        np.testing.assert_allclose(a[name], b[name], rtol=rtol, atol=atol, err_msg=name)
    np.testing.assert_allclose(a.final_state, b.final_state, rtol=rtol, atol=atol)


CASES = [
    ("scara_sim1.yaml", ["controller={type: task_pd, jacobian_scale: 0.8}", *UNCERTAIN]),
    ("scara_sim1.yaml", ["controller={type: sliding_mode, jacobian_scale: 0.8}", *UNCERTAIN]),
    ("scara_sim2.yaml", ["controller={type: sliding_mode, jacobian_scale: 0.8, boundary: 0.0}"]),
    ("scara_sim1.yaml", ["controller={type: joint_pid}", *UNCERTAIN]),
    ("scara_sim2.yaml", ["controller={type: computed_voltage}", *UNCERTAIN]),
    ("ur5_circle.yaml", ["controller={type: task_pd, damping: 0.01}"]),  # 3 of 6: dls
    ("ur5_circle.yaml", ["controller={type: computed_voltage, damping: 0.01}"]),
    ("ur5_circle.yaml", ["controller={type: joint_pid}"]),
    ("ur5_pose.yaml", []),  # the paper's controller, pose task: exact inverse, Sigma
    ("ur5_pose.yaml", ["controller={type: task_pd, kp: 100.0, kd: 20.0}"]),
    ("ur5_pose.yaml", ["controller={type: sliding_mode, bound: 1.0}"]),
    # gains: auto: the voltage scale (a full matrix) and, on the redundant Panda, the posture
    ("panda_circle.yaml", ["controller={type: task_pd, gains: auto, damping: 0.01}"]),
    ("panda_circle.yaml", ["controller={type: sliding_mode, gains: auto, damping: 0.01}"]),
    ("panda_circle.yaml", ["controller={type: computed_voltage, gains: auto, damping: 0.01}"]),
    ("panda_circle.yaml", ["controller={type: joint_pid, gains: auto}", *UNCERTAIN]),
    ("scara_sim1.yaml", ["controller={type: sliding_mode, gains: auto}", *UNCERTAIN]),
]


@pytest.mark.slow
@pytest.mark.parametrize("config, overrides", CASES)
def test_each_law_gives_the_numpy_record_through_both_loops(
    config: str, overrides: list[str]
) -> None:
    exp = Experiment.build(load_config(CONFIGS / config, ["duration=0.3", *overrides]))
    runs = _three_ways(exp)
    _compare(runs["tick"], runs["numpy"], rtol=1e-8, atol=1e-10)
    _compare(runs["pinocchio"], runs["tick"], rtol=1e-8, atol=1e-10)
    _compare(runs["loop"], runs["tick"], rtol=1e-13, atol=1e-15)


@pytest.mark.slow
@pytest.mark.parametrize("config, overrides", [
    ("scara_sim1.yaml", []),
    ("scara_sim1.yaml", ["controller={type: sliding_mode, jacobian_scale: 0.8}"]),
    ("ur5_pose.yaml", []),
])  # fmt: skip
def test_a_noisy_quantised_delayed_sensor_gives_the_same_run_in_both_loops(
    config: str, overrides: list[str]
) -> None:
    exp = Experiment.build(load_config(CONFIGS / config, ["duration=0.3", *SENSOR, *overrides]))
    assert exp.sensor is not None
    runs = _three_ways(exp)
    _compare(runs["loop"], runs["tick"], rtol=1e-13, atol=1e-15)
    # numpy vs compiled law: the noise amplifies rounding differences through A = dV / T
    _compare(runs["tick"], runs["numpy"], rtol=1e-4, atol=1e-6)


def _reference_sensor(sensor: Sensor, states: list[tuple[np.ndarray, np.ndarray]]) -> list:
    """The sensor model evaluated plainly: NumPy's generator, a deque of measurements."""
    rng = np.random.default_rng(sensor.seed)
    buffer: deque = deque()
    out = []
    for q, qd in states:
        q_m, qd_m = q.copy(), qd.copy()
        if sensor.noise_q > 0:
            q_m += rng.normal(0.0, sensor.noise_q, sensor.n)
        if sensor.noise_qd > 0:
            qd_m += rng.normal(0.0, sensor.noise_qd, sensor.n)
        if sensor.quantization > 0:
            q_m = np.round(q_m / sensor.quantization) * sensor.quantization
        buffer.append((q_m, qd_m))
        if len(buffer) > sensor.delay_ticks + 1:
            buffer.popleft()
        out.append(buffer[0])
    return out


@pytest.mark.parametrize("kw", [
    {"noise_q": 1e-3}, {"noise_qd": 1e-2, "delay_ticks": 1},
    {"noise_q": 1e-4, "noise_qd": 1e-3, "quantization": 1e-3, "delay_ticks": 3, "seed": 7},
    {"quantization": 0.01},
])  # fmt: skip
def test_the_sensor_measures_its_documented_model(kw: dict[str, Any]) -> None:
    rng = np.random.default_rng(3)
    states = [(rng.normal(size=4), rng.normal(size=4)) for _ in range(20)]
    sensor = Sensor(4, **kw)
    for _ in range(2):  # and again after a reset
        sensor.reset()
        got = [sensor.measure(q, qd) for q, qd in states]
        for (q, qd), (q_r, qd_r) in zip(got, _reference_sensor(sensor, states), strict=True):
            np.testing.assert_array_equal(q, q_r)
            np.testing.assert_array_equal(qd, qd_r)


def test_the_kernels_log3_is_pinocchios() -> None:
    rng = np.random.default_rng(0)
    for angle in (0.0, 1e-9, 1e-6, 1e-3, 0.5, 2.0, 3.1, np.pi - 1e-7, np.pi):
        for _ in range(20):
            axis = rng.normal(size=3)
            R = pin.exp3(axis / np.linalg.norm(axis) * angle)
            np.testing.assert_allclose(log3(R), pin.log3(R), rtol=0, atol=1e-12)


@pytest.mark.parametrize("config", ["scara_sim1.yaml", "ur5_circle.yaml", "panda_circle.yaml"])
def test_inverse_dynamics_and_bias_acceleration_are_pinocchios(config: str) -> None:
    robot = Experiment.build(load_config(CONFIGS / config, ["duration=0.01"])).robot
    tree = KinematicTree.from_pinocchio(robot.model).kernel()
    frame = robot.model.frames[robot.frame_id]
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = np.clip(rng.uniform(-2, 2, robot.nv), robot.lower_limits, robot.upper_limits)
        qd, qdd = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        tau = robot.mass_matrix(q) @ qdd + robot.coriolis(q, qd) + robot.gravity(q)
        np.testing.assert_allclose(rnea(q, qd, qdd, tree), tau, rtol=1e-12, atol=1e-11)
        bias = bias_acceleration(q, qd, int(frame.parentJoint) - 1,
                                 np.array(frame.placement.translation), tree)  # fmt: skip
        np.testing.assert_allclose(bias, robot.task_bias_acceleration(q, qd), atol=1e-12)


def _shipped() -> list[tuple[str | Path, dict[str, Any]]]:
    """Every shipped configuration, and every scenario x variant of the compare studies."""
    cases: list[tuple[str | Path, dict[str, Any]]] = [
        (p.name, {}) for p in sorted(CONFIGS.glob("*.yaml"))
        if not p.stem.startswith(("compare_", "sweep_"))  # the study specs
    ]  # fmt: skip
    for path in sorted(CONFIGS.glob("compare_*.yaml")):
        spec: CompareSpec = read_spec(path, CompareSpec)
        for scen in spec.scenarios.values():
            for updates in spec.variants.values():
                cases.append((scen.config, {**spec.common, **scen.set, **updates}))
    return cases


@pytest.mark.slow
@pytest.mark.parametrize("config, updates", _shipped())
def test_every_shipped_config_takes_the_compiled_loop(
    config: str | Path, updates: dict[str, Any]
) -> None:
    loaded = load_config(CONFIGS / config, ["duration=0.01"], updates=updates)
    assert Experiment.build(loaded).run().meta["loop"] == "compiled"


def test_joint_pid_on_a_pose_task_runs_the_compiled_law_on_pinocchios_kinematics() -> None:
    overrides = ["duration=0.2", "controller={type: joint_pid}"]
    exp = Experiment.build(load_config(CONFIGS / "ur5_pose.yaml", overrides))
    assert isinstance(exp.controller, TaskController)
    assert not exp.controller.compiled
    cfg = exp.loaded.config
    args: dict[str, Any] = dict(duration=cfg.duration, sampling_period=cfg.sampling_period,
                                substeps=exp.substeps, x0=exp.x0)  # fmt: skip
    ours = simulate(exp.arm, exp.controller, exp.trajectory, **args)
    ref = REFERENCES[type(exp.controller)](exp.robot, exp.motors, cfg.sampling_period,
                                           exp.controller.params, exp.task)  # fmt: skip
    theirs = simulate(exp.arm, ref, exp.trajectory, **args)
    assert ours.meta["loop"] == "python"
    _compare(ours, theirs, rtol=1e-8, atol=1e-10)
