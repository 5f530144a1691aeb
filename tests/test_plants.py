"""The plant protocol: two implementations (and the bench's MuJoCo one) behind one interface,
the backend choice said and refused, one status enum, one electric model."""

from __future__ import annotations

import ast
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import CONFIGS, ROOT
from test_joints import _helical_robot
from voltarm import ElectricArm, MotorBank, Robot
from voltarm.config import load_config
from voltarm.control.task_pd import TaskPDController, TaskPDParams
from voltarm.errors import (
    BackendError,
    BackendFallbackWarning,
    JointLimitError,
    TimingError,
    VoltarmError,
)
from voltarm.experiment import Experiment
from voltarm.plants import (
    LIMIT_TOLERANCE,
    CompiledArm,
    CompiledPlant,
    ElectricModel,
    FixedStepPlant,
    PinocchioArm,
    Plant,
    electric_arm,
)
from voltarm.sim import SimResult, simulate
from voltarm.status import Status
from voltarm.trajectories import Line


def _short_sim1(*overrides: str) -> Experiment:
    return Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=0.3", *overrides]))


def test_the_kernels_take_their_status_codes_from_the_status_enum() -> None:
    # a kernel compiles its codes in as plain integers: each must be ``int(Status.NAME)``, never
    # a literal of its own that could drift from the enumeration the loops translate
    names = {status.name for status in Status}
    for path in sorted((ROOT / "src" / "voltarm" / "kernels").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Assign):
                continue
            for target in node.targets:
                if isinstance(target, ast.Name) and target.id.strip("_") in names:
                    value = ast.unparse(node.value)
                    assert value == f"int(Status.{target.id.strip('_')})", (path.name, value)


def test_both_plants_implement_the_protocol(scara: Robot, scara_motors: MotorBank) -> None:
    compiled = ElectricArm(scara, scara_motors)
    reference = ElectricArm(scara, scara_motors, backend="pinocchio")
    assert type(compiled) is CompiledArm and type(reference) is PinocchioArm
    for arm in (compiled, reference):
        assert isinstance(arm, Plant) and isinstance(arm.electric, ElectricModel)
        assert arm.state_size == 9 and arm.description.joint_names == tuple(scara.joint_names)
        assert arm.description.backend == arm.backend and not arm.backend_reason
    assert isinstance(compiled, CompiledPlant) and not isinstance(reference, CompiledPlant)
    # one sampling period, the same from both, and the status from one enumeration
    x = compiled.initial_state([0.3, 1.2, 0.2], [0.1, -0.2, 0.05], [1.0, -2.0, 0.5])
    v, phi = np.array([60.0, -5.0, 3.0]), np.array([0.5, 0.0, -0.5])
    (xa, sa), (xb, sb) = (arm.advance(x, v, phi, 1e-3, 4) for arm in (compiled, reference))
    assert sa == sb == Status.OK
    np.testing.assert_allclose(xa, xb, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(compiled.amplifier(v), [40.0, -5.0, 3.0])


def test_the_limit_check_is_the_electric_models(scara: Robot, scara_motors: MotorBank) -> None:
    arm = ElectricArm(scara, scara_motors)
    upper = arm.electric.upper[2]
    q = np.array([0.0, 0.0, upper + 0.5 * LIMIT_TOLERANCE])
    assert arm.limit_violation(q) is None
    q[2] = upper + 2 * LIMIT_TOLERANCE
    assert arm.limit_violation(q) == 2 and arm.limit_violation(q, check_limits=False) is None
    assert arm.describe_state([2, 4, 8]) == "q[joint3], qd[joint2], I[joint3]"


def test_auto_reports_the_fallback_in_one_line(tmp_path: Path) -> None:
    robot = _helical_robot(tmp_path)
    motors = MotorBank.for_effort_limits(robot.joint_names, [10.0, 10.0])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm = ElectricArm(robot, motors, backend="auto")
    assert len(caught) == 1 and caught[0].category is BackendFallbackWarning
    line = str(caught[0].message)
    assert "\n" not in line and "'screw'" in line and line == arm.backend_reason
    assert isinstance(arm, PinocchioArm) and arm.description.backend_reason == line
    x = arm.initial_state([0.3, -0.7])
    ctrl = TaskPDController(robot, motors, 1e-3, TaskPDParams(damping=0.01))
    start = robot.task_position(x[:2])
    line_path = Line(start, start + np.array([0.0, 0.01, 0.0]), 0.05)
    result = simulate(arm, ctrl, line_path, duration=0.02, sampling_period=1e-3, substeps=4, x0=x)
    assert result.meta["plant_backend"] == "pinocchio"
    assert result.meta["plant_backend_reason"] == line


def test_the_factory_chooses_and_the_base_class_calls_it(tmp_path: Path) -> None:
    robot = _helical_robot(tmp_path)
    motors = MotorBank.for_effort_limits(robot.joint_names, [10.0, 10.0])
    assert set(ElectricArm.ARM_CLASSES) == {"compiled", "pinocchio"}
    assert ElectricArm.ARM_CLASSES["compiled"] is CompiledArm
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        by_factory = electric_arm(robot, motors)
        by_class = ElectricArm(robot, motors)
    # both spellings choose the same backend and say so once each, at the caller's line
    assert type(by_factory) is type(by_class) is PinocchioArm
    assert by_factory.backend_reason == by_class.backend_reason != ""
    assert [Path(w.filename).name for w in caught] == [Path(__file__).name] * 2
    assert caught[0].lineno + 1 == caught[1].lineno
    # a backend's own class takes no other backend's name
    with pytest.raises(BackendError, match="PinocchioArm is the 'pinocchio' backend"):
        PinocchioArm(robot, motors, backend="compiled")


def test_compiled_refuses_naming_the_joint(tmp_path: Path) -> None:
    robot = _helical_robot(tmp_path)
    motors = MotorBank.for_effort_limits(robot.joint_names, [10.0, 10.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fallback warning either: a refusal
        with pytest.raises(BackendError, match=r"compiled plant cannot simulate.*'screw'") as info:
            ElectricArm(robot, motors, backend="compiled")
        assert info.value.joint == "screw"
        with pytest.raises(BackendError, match="screw"):
            CompiledArm(robot, motors)
    with pytest.raises(VoltarmError, match="unknown plant backend 'numba'"):
        ElectricArm(robot, motors, backend="numba")


def test_backend_pinocchio_gives_the_compiled_record_on_sim1() -> None:
    runs = {b: _short_sim1(f"integration.backend={b}").run() for b in ("compiled", "pinocchio")}
    fast, ref = runs["compiled"], runs["pinocchio"]
    assert fast.meta["plant_backend"] == "compiled" and fast.meta["loop"] == "compiled"
    assert ref.meta["plant_backend"] == "pinocchio" and ref.meta["loop"] == "python"
    assert "plant_backend_reason" not in ref.meta
    assert set(fast.signals) == set(ref.signals) and len(fast) == len(ref) == 300
    for name in fast.signals:
        np.testing.assert_allclose(ref[name], fast[name], rtol=1e-12, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(ref.final_state, fast.final_state, rtol=1e-12, atol=1e-12)


def test_both_plants_stop_with_the_same_message() -> None:
    out = {}
    for backend in ("compiled", "pinocchio"):
        overrides = ["duration=2.0", f"integration.backend={backend}"]
        exp = Experiment.build(load_config(CONFIGS / "scara_sim2.yaml", overrides))
        start = exp.robot.task_position(exp.x0[:3])
        exp.trajectory = Line(start, start + np.array([0.0, 0.0, -0.3]), 1.0)
        with pytest.raises(JointLimitError) as info:
            exp.run()
        out[backend] = info.value
    assert str(out["compiled"]) == str(out["pinocchio"]) and "joint3" in str(out["compiled"])
    a, b = out["compiled"].result, out["pinocchio"].result
    assert isinstance(a, SimResult) and isinstance(b, SimResult) and len(a) == len(b)


def test_the_mujoco_plant_runs_through_the_protocol() -> None:
    import mujoco  # noqa: F401  (a test dependency: the bench's third plant is tested, not skipped)

    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from mujoco_plant import MujocoArm
    finally:
        sys.path.remove(str(ROOT / "bench"))
    exp = _short_sim1()
    cfg = exp.loaded.config
    mj = MujocoArm(exp.robot, exp.motors, cfg.sampling_period, exp.substeps)
    assert isinstance(mj, Plant) and not isinstance(mj, CompiledPlant)
    kwargs: dict[str, Any] = dict(duration=cfg.duration, sampling_period=cfg.sampling_period,
                                  substeps=exp.substeps, x0=exp.x0)  # fmt: skip
    theirs = simulate(mj, exp.controller, exp.trajectory, exp.disturbances, **kwargs)
    ours = exp.run()
    assert theirs.completed and theirs.meta["plant_backend"] == "mujoco"
    assert theirs.meta["loop"] == "python"
    np.testing.assert_allclose(theirs["q"], ours["q"], atol=1e-4)
    # its step is part of its model: the loop must run at it
    assert isinstance(mj, FixedStepPlant) and not isinstance(exp.arm, FixedStepPlant)
    kwargs["substeps"] = 2 * exp.substeps
    with pytest.raises(TimingError, match=r"plant's step is fixed at 4 substeps per period"):
        simulate(mj, exp.controller, exp.trajectory, **kwargs)
    slow = MujocoArm(exp.robot, exp.motors, 2 * cfg.sampling_period, 2 * exp.substeps)
    with pytest.raises(TimingError, match=r"plant's sampling period 0.002 s is not the loop's"):
        simulate(slow, exp.controller, exp.trajectory, **kwargs)


def test_one_driver_calls_back_the_same_way_for_both_loops() -> None:
    calls: dict[bool, tuple[list[tuple[int, int]], list[tuple[int, float, np.ndarray]]]] = {}
    for compiled in (True, False):
        exp = _short_sim1("duration=0.5")
        done: list[tuple[int, int]] = []
        ticks: list[tuple[int, float, np.ndarray]] = []
        cfg = exp.loaded.config
        res = simulate(
            exp.arm, exp.controller, exp.trajectory, exp.disturbances,
            duration=cfg.duration, sampling_period=cfg.sampling_period, substeps=exp.substeps,
            x0=exp.x0, compiled=compiled,
            progress=lambda k, total: done.append((k, total)),  # noqa: B023
            on_tick=lambda k, t, q, x_d: ticks.append((k, t, q.copy())),  # noqa: B023
            on_tick_every=40,
        )  # fmt: skip
        assert res.meta["loop"] == ("compiled" if compiled else "python")
        calls[compiled] = (done, ticks)
    assert calls[True][0] == calls[False][0] == [(250, 500), (500, 500), (500, 500)]
    assert [k for k, _, _ in calls[True][1]] == [k for k, _, _ in calls[False][1]]
    for (_, t_a, q_a), (_, t_b, q_b) in zip(calls[True][1], calls[False][1], strict=True):
        assert t_a == t_b
        np.testing.assert_allclose(q_a, q_b, rtol=1e-12, atol=1e-12)


def test_the_electric_model_is_frozen(scara: Robot, scara_motors: MotorBank) -> None:
    arm = ElectricArm(scara, scara_motors, viscous=0.1)
    with pytest.raises(AttributeError):
        arm.electric.v_max = np.zeros(3)  # type: ignore[misc]  # the refusal under test
    with pytest.raises(ValueError, match="read-only"):
        arm.electric.viscous[0] = 1.0
    np.testing.assert_array_equal(arm.electric.km_r, scara_motors.Km / scara_motors.r)
    np.testing.assert_array_equal(arm.electric.armature, scara_motors.reflected_inertia)
