"""The record's ``psi``, the lumped uncertainty the paper's estimator ``f`` learns
(docs/gains.md section 2: ``v = Sigma Jh^+ A + psi``, so that ``s = psi - f``).

Truth: the SCARA's closed-form dynamics and kinematics (tests/scara_closed_form.py) with the
payload, the motor errors and the friction of the uncertainty section, on the recorded true
state; on other arms, Pinocchio's frame acceleration with the plant's joint accelerations; and
the law's own ``s``, which ``psi - f`` must approach as the sampling period shrinks (the law
measures the task acceleration by a backward difference over one tick).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import scara_closed_form as cf
from conftest import CONFIGS
from voltarm.config import load_config
from voltarm.experiment import Experiment, build_motors, build_plant, build_robot
from voltarm.robot.task import damped_solve
from voltarm.sim import SimResult
from voltarm.sim.lumped import lumped_truth

SIM1 = CONFIGS / "scara_sim1.yaml"
#: The plant differs from the controller's model in every way the uncertainty section allows.
UNCERTAIN = [
    "uncertainty.payload_mass=1.5",
    "uncertainty.motor_scale={R: 1.2, L: 0.8, Kb: 1.1, Km: 0.9, J: 1.3, B: 2.0}",
    "uncertainty.viscous_friction=[0.5, 0.3, 2.0]",
    "uncertainty.coulomb_friction=[0.2, 0.1, 1.0]",
    "uncertainty.sensor.noise_q=1e-6",
    "uncertainty.sensor.noise_qd=1e-4",
]


def _run(overrides: list[str], config: object = SIM1) -> tuple[Experiment, SimResult]:
    exp = Experiment.build(load_config(config, overrides))  # type: ignore[arg-type]
    return exp, exp.run()


def _closed_form_psi(result: SimResult, payload: float, motor: dict[str, float],
                     viscous: np.ndarray, coulomb: np.ndarray) -> np.ndarray:  # fmt: skip
    """psi = v - Jh^-1 (J qdd + Jdot qd), Sigma = 1 and Jh = 0.8 J as in Simulation 1, qdd of
    ``(D + J_m / r^2) qdd + C qd + G = Km I / r - B qd / r^2 - friction``."""
    R_, J_m, B_, Km, r = 1.6, 2e-4, 1e-3, 0.26, 0.01
    J_m, B_, Km = J_m * motor.get("J", 1), B_ * motor.get("B", 1), Km * motor.get("Km", 1)
    del R_  # the circuit's side is the applied voltage itself
    m3 = cf.M3 + payload
    out = np.empty_like(result["v"])
    for k in range(len(result)):
        q, qd, current = result["q"][k], result["qd"][k], result["I"][k]
        friction = viscous * qd + coulomb * np.tanh(qd / 1e-3)
        tau = Km * current / r - B_ * qd / r**2 - friction
        D = cf.mass_matrix(q, m3) + np.eye(3) * J_m / r**2
        qdd = np.linalg.solve(D, tau - cf.coriolis(q, qd, m3) - cf.gravity(q, m3))
        A = cf.jacobian(q) @ qdd + cf.jacobian_rate_times(q, qd)
        out[k] = result["v"][k] - np.linalg.solve(0.8 * cf.jacobian(q), A)
    return out


def test_psi_is_the_closed_form_lumped_uncertainty_of_the_true_plant() -> None:
    _, result = _run(["duration=0.3", *UNCERTAIN])
    motor = {"R": 1.2, "L": 0.8, "Kb": 1.1, "Km": 0.9, "J": 1.3, "B": 2.0}
    viscous, coulomb = np.array([0.5, 0.3, 2.0]), np.array([0.2, 0.1, 1.0])
    truth = _closed_form_psi(result, 1.5, motor, viscous, coulomb)
    np.testing.assert_allclose(result["psi"], truth, rtol=1e-9, atol=1e-8)
    # the check can fail: the nominal plant's psi (no payload, the table's motors, no friction)
    # differs by volts, and so does s + f, the law's own view through the noisy sensor
    nominal = _closed_form_psi(result, 0.0, {}, np.zeros(3), np.zeros(3))
    assert np.max(np.abs(nominal - truth)) > 0.5
    assert np.max(np.abs(result["s"] + result["f"] - truth)) > 0.5


def _residual(result: SimResult) -> np.ndarray:
    """``max_i |s_i - (psi_i - f_i)|`` per tick [V]."""
    return np.abs(result["s"] - (result["psi"] - result["f"])).max(axis=1)


def test_s_is_psi_minus_f_to_the_precision_of_the_sampling() -> None:
    # s measures the task acceleration by the backward difference of J qd over a tick; psi
    # takes the plant's at the tick: their difference, and nothing else, is s - (psi - f)
    runs = {(T, sub): _run(["duration=1.0", f"sampling_period={T}",
                            f"integration.substeps={sub}"])[1]
            for T, sub in ((0.001, 4), (0.001, 16), (0.0005, 4))}  # fmt: skip
    coarse, fine_rk4, half_T = runs[(0.001, 4)], runs[(0.001, 16)], runs[(0.0005, 4)]
    for result in runs.values():  # the voltage never saturates: v_cmd = v
        np.testing.assert_array_equal(result["v_cmd"], result["v"])
    r1, r16, r_half = _residual(coarse), _residual(fine_rk4), _residual(half_T)
    late1, late_half = coarse.t >= 0.5, half_T.t >= 0.5
    # after the start, s = psi - f to 1e-3 of psi's size (measured: 1.8e-3 V of 3.7 V)
    scale = np.abs(coarse["psi"][late1]).max()
    assert r1[late1].max() < 1e-3 * scale, (r1[late1].max(), scale)
    # halving the sampling period shrinks it: to 0.56 over the whole run (from tick 1; tick
    # 0's measured acceleration is 0 by definition; the largest are while the currents build
    # up), to 0.26 after the start (measured)
    assert r_half[1:].max() < 0.65 * r1[1:].max(), (r_half[1:].max(), r1[1:].max())
    assert r_half[late_half].max() < 0.35 * r1[late1].max()
    # four times finer RK4 steps change it by 1e-6 of itself (measured): it is not the
    # integrator's error
    assert np.max(np.abs(r16 - r1)) < 1e-4 * r1[1:].max()


def _predicted_residual(exp: Experiment, result: SimResult) -> np.ndarray:
    """``Sigma Jh^+ (A_true - A_measured)`` [V], per tick, with Pinocchio's frame acceleration
    of the plant's joint accelerations and the law's ``Jh = scale J`` (ideal sensor)."""
    robot, ctrl = exp.robot, exp.controller
    model, data, fid = robot.model, robot.model.createData(), robot.frame_id
    rows, n = exp.task.rows, robot.nv
    scale, damping = ctrl.params.jacobian_scale, ctrl.params.damping  # type: ignore[attr-defined]
    sigma = ctrl.voltage_scale  # type: ignore[attr-defined]
    A_measured = result["A_d"][:, rows] - result["edd"]
    out = np.empty_like(result["v"])
    for k in range(len(result)):
        q, qd = result["q"][k], result["qd"][k]
        x = np.concatenate([q, qd, result["I"][k]])
        qdd = exp.arm.derivative(x, result["v"][k], result["phi"][k])[n : 2 * n]
        pin.forwardKinematics(model, data, q, qd, qdd)
        pin.updateFramePlacements(model, data)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3][rows]
        out[k] = sigma @ damped_solve(scale * J, acc.linear[rows] - A_measured[k], damping)
    return out


def test_on_a_redundant_arm_s_minus_psi_minus_f_is_the_measured_accelerations_error() -> None:
    # the Panda: 7 joints, a 3-D task, damped least squares, the null-space posture, a matrix
    # Sigma; the posture term is known to the law and left out of psi as out of s
    exp, result = _run(["duration=0.05"], CONFIGS / "panda_circle.yaml")
    assert exp.controller.params.null_space.gain > 0  # type: ignore[attr-defined]
    predicted = _predicted_residual(exp, result)
    measured = result["s"] - (result["psi"] - result["f"]) - (result["v_cmd"] - result["v"])
    np.testing.assert_allclose(measured[1:], predicted[1:], rtol=1e-7, atol=1e-7)
    assert np.max(np.abs(predicted[1:])) > 1e-3  # the check is not 0 = 0


@pytest.mark.parametrize("config", ["scara_sim1", "ur5_pose"])
def test_pinocchio_s_frame_acceleration_gives_the_same_psi(config: str) -> None:
    # the compiled plant's psi reads the task frame's acceleration from its own ABA; a plant
    # without compiled kernels takes Pinocchio's classical frame acceleration (the angular
    # rows too, on the UR5's pose task) of its derivative's qdd
    extra = UNCERTAIN[:4] if config == "scara_sim1" else ["uncertainty.payload_mass=0.5"]
    exp, result = _run(["duration=0.1", *extra], CONFIGS / f"{config}.yaml")
    loaded = load_config(CONFIGS / f"{config}.yaml", ["integration.backend=pinocchio", *extra])
    robot = build_robot(loaded)
    arm, _ = build_plant(loaded, robot, build_motors(loaded, robot))
    assert arm.backend == "pinocchio" and exp.arm.backend == "compiled"
    lumped = lumped_truth(arm, exp.controller)
    assert lumped is not None
    psi = lumped.fill(result["q"], result["qd"], result["I"], result["v"], result["phi"])
    np.testing.assert_allclose(psi, result["psi"], rtol=1e-9, atol=1e-9)


def test_a_decimated_record_keeps_psi_of_its_ticks() -> None:
    _, every = _run(["duration=0.2"])
    _, fourth = _run(["duration=0.2", "outputs.record_every=4"])
    np.testing.assert_array_equal(fourth["psi"], every["psi"][::4])
    for name in ("v", "s", "f"):
        np.testing.assert_array_equal(fourth[name], every[name][::4])


def test_a_controller_without_an_estimator_records_no_psi(tmp_path: object) -> None:
    import yaml

    raw = yaml.safe_load(SIM1.read_text())
    raw["controller"] = {"type": "task_pd", "jacobian_scale": 0.8}
    raw["robot"]["urdf"] = str(CONFIGS.parent / "robots" / "scara" / "scara.urdf")
    raw["motors"] = str(CONFIGS.parent / "robots" / "scara" / "motors.yaml")
    path = tmp_path / "pd.yaml"  # type: ignore[operator]
    path.write_text(yaml.safe_dump(raw))
    _, result = _run(["duration=0.05"], path)
    assert "psi" not in result and "f" not in result
