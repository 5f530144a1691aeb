"""Adding a controller: one file and one registry line (``docs/controller.md``, "Adding a
controller"). The worked example of the docs, a task-space PD whose law clips its own command,
is written out here as a controller module would be, registered, and run through the compiled
loop and the Python loop, which give the same record; a controller whose kernel tuples live
outside voltarm is compiled for this process only, never written into the shared cache."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from numba import njit
from pydantic import Field, PositiveFloat

from conftest import CONFIGS
from voltarm.config import load_config
from voltarm.control import CONTROLLERS, ControllerParams, register
from voltarm.control.common import TaskController, TaskState, measure_into
from voltarm.errors import ConfigError
from voltarm.experiment import Experiment
from voltarm.kernels.dispatch import TICKS, register_tick
from voltarm.kernels.loop import closed_loop
from voltarm.kernels.task import TaskLaw, inverse_apply, scaled
from voltarm.sim import simulate

# --- the controller's module (docs/controller.md, "Adding a controller") ----------------------


class ClippedPDParams(ControllerParams):
    """Gains [1/s^2, 1/s], the law's own voltage limit [V] and the inverse's damping."""

    kp: PositiveFloat = 388.0
    kd: PositiveFloat = 108.0
    limit: PositiveFloat = 10.0
    jacobian_scale: PositiveFloat = 1.0
    damping: float = Field(default=0.0, ge=0.0)


class ClippedPDKernelParams(NamedTuple):
    """What the compiled law takes: the task and inverse, the gains, the limit."""

    law: TaskLaw
    kp: float
    kd: float
    limit: float


@njit(error_model="numpy")
def clipped_pd_tick(k, x, X_d, V_d, A_d, tree, prm, st, log):  # type: ignore[no-untyped-def]
    """``v = clip(Jh^-1 (edd + A + kd ed + kp e), -limit, limit)``."""
    J, A, _ = measure_into(k, x, X_d, V_d, A_d, tree, prm.law, st, log)
    m = A.shape[0]
    rhs = np.empty((m, 1))
    for i in range(m):
        rhs[i, 0] = log.edd[k, i] + A[i] + prm.kd * log.ed[k, i] + prm.kp * log.e[k, i]
    sol = inverse_apply(scaled(J, prm.law.scale), rhs, prm.law.exact, prm.law.damping)
    for i in range(sol.shape[0]):
        log.v_cmd[k, i] = min(max(sol[i, 0], -prm.limit), prm.limit)


class ClippedPDController(TaskController):
    """Task-space PD voltage law that clips its own command at ``±limit``."""

    params: ClippedPDParams

    def _kernel(self) -> tuple[ClippedPDKernelParams, TaskState]:
        p = self.params
        prm = ClippedPDKernelParams(self._law(), float(p.kp), float(p.kd), float(p.limit))
        return prm, self._task_state


# --------------------------------------------------------------------------------------------


@pytest.fixture()
def clipped_pd() -> Iterator[type[ClippedPDController]]:
    """The two registry lines of the module (its import would run them), undone afterwards so
    that the registry and the generated docs stay as shipped."""
    register_tick(ClippedPDKernelParams, clipped_pd_tick)
    register("clipped_pd", ClippedPDParams)(ClippedPDController)
    try:
        yield ClippedPDController
    finally:
        CONTROLLERS.pop("clipped_pd", None)
        TICKS.pop(ClippedPDKernelParams, None)


def _index() -> Path:
    return Path(closed_loop._cache._cache_file._index_path)  # type: ignore[attr-defined]


@pytest.mark.slow
def test_a_controller_in_one_file_runs_in_both_loops_with_the_same_record(
    clipped_pd: type[ClippedPDController],
) -> None:
    overrides = ["duration=0.3", "controller={type: clipped_pd, jacobian_scale: 0.8, limit: 5.0}"]
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", overrides))
    assert type(exp.controller) is clipped_pd and exp.controller.compiled
    cfg = exp.loaded.config
    index_before = _index().read_bytes() if _index().is_file() else b""
    runs = {
        loop: simulate(exp.arm, exp.controller, exp.trajectory, exp.disturbances,
                       duration=cfg.duration, sampling_period=cfg.sampling_period,
                       substeps=exp.substeps, x0=exp.x0, compiled=loop == "compiled")
        for loop in ("compiled", "python")
    }  # fmt: skip
    assert {loop: r.meta["loop"] for loop, r in runs.items()} == {
        "compiled": "compiled", "python": "python",
    }  # fmt: skip
    a, b = runs["compiled"], runs["python"]
    assert set(a.signals) == set(b.signals) and len(a) == len(b) == 300
    for name in a.signals:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-13, atol=1e-15, err_msg=name)
    v = a["v_cmd"]
    # the law ran: the first ticks ask for more than the limit, which the law itself clips
    assert np.max(np.abs(v)) == 5.0 and np.mean(np.abs(v) == 5.0) < 0.5
    # the run tracks: the same law unclipped is the task PD of the baselines
    assert np.max(np.linalg.norm(a["e"][-100:], axis=1)) < 0.05
    # its types are this test's: none of them enters the shared index of the compiled loop
    # (which another process may extend meanwhile with the shipped controllers' types)
    index_after = _index().read_bytes() if _index().is_file() else b""
    assert b"ClippedPD" not in index_before and b"ClippedPD" not in index_after


def test_a_controller_without_a_measured_law_needs_the_compiled_kinematics(
    clipped_pd: type[ClippedPDController],
) -> None:
    overrides = ["duration=0.01", "controller={type: clipped_pd}"]
    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", overrides))
    assert isinstance(exp.controller, ClippedPDController)
    with pytest.raises(ConfigError, match="clipped_pd: the law runs on the compiled kinematics"):
        clipped_pd(exp.robot, exp.motors, 1e-3, exp.controller.params, exp.task, compiled=False)
