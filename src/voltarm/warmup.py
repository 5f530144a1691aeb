"""Compiling the simulation kernels ahead of the first run (``voltarm warmup``).

Numba compiles the kernels on their first call and caches them on disk
(:func:`voltarm.kernels.cache_dir`); the first run on a new machine (or after an upgrade) pays
for it. ``voltarm warmup`` pays it up front: it simulates a few ticks of a small experiment on
each path a run can take (the compiled closed loop of the paper's controller, and the Python
loop over the compiled plant and controller tick), which compiles every kernel those paths call.
The kernels' types do not depend on the arm, so one small experiment covers every arm.
"""

from __future__ import annotations

import contextlib
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: The experiment warmup simulates when given none: a few ticks of the paper's controller on
#: an arm of example-robot-data, so that it runs from an installed package.
DEFAULT_EXPERIMENT = """\
name: warmup
robot: {name: ur5}
controller: {type: fuzzy_task_space, kp: 100.0, kd: 20.0, alpha: 0.1}
trajectory: {type: circle, center: [0, 0, 0], radius: 0.02, period: 2.0, relative: true}
duration: 0.005
sampling_period: 0.001
outputs: {figures: false, playback: false}
"""


def kernels_cached() -> bool:
    """Whether the compiled closed loop is in numba's cache (a run will not compile it).

    Reads numba's index file of the kernel; on a numba whose cache layout differs, says True
    (no message rather than a wrong one).
    """
    import os

    from voltarm.kernels.loop import closed_loop

    try:
        index = closed_loop._cache._cache_file._index_path  # type: ignore[attr-defined]
    except AttributeError:
        return True
    return bool(os.path.isfile(index))


def warmup(config: str | Path | None = None, log: Callable[[str], None] = print) -> float:
    """Compile (or load from the cache) the kernels a run uses; returns the seconds it took.

    Args:
        config: An experiment YAML to take the robot and controller from (its horizon is cut to
            a few ticks); default :data:`DEFAULT_EXPERIMENT`.
        log: Where the lines of progress go.
    """
    from voltarm.compile_ahead import filling
    from voltarm.config import load_config
    from voltarm.control.fuzzy_task_space import FuzzyTaskSpaceController, FuzzyTaskSpaceParams
    from voltarm.experiment import Experiment
    from voltarm.kernels import cache_dir
    from voltarm.sim import simulate

    t0 = time.perf_counter()
    with filling(), tempfile.TemporaryDirectory() as tmp:  # on two cores, as a first run
        if config is None:
            config = Path(tmp) / "warmup.yaml"
            config.write_text(DEFAULT_EXPERIMENT)
        loaded = load_config(config, ["duration=0.005"])
        exp = Experiment.build(loaded)
        cfg = loaded.config
        log(f"compiling the simulation kernels into {cache_dir()} (once per machine)")
        exp.run()  # the compiled closed loop (the paper's controller)
        params = exp.loaded.controller
        if isinstance(params, FuzzyTaskSpaceParams):
            # the Python loop over the compiled plant and the compiled controller tick
            ctrl = FuzzyTaskSpaceController(exp.robot, exp.motors, cfg.sampling_period,
                                            params, exp.task)  # fmt: skip
            simulate(exp.arm, ctrl, exp.trajectory, exp.disturbances, duration=cfg.duration,
                     sampling_period=cfg.sampling_period, substeps=exp.substeps, x0=exp.x0,
                     compiled=False)  # fmt: skip
    return time.perf_counter() - t0


def compile_before_workers(
    config: str | Path, updates: dict[str, Any], log: Callable[[str], None] = print
) -> None:
    """Compile the kernels of one point of a study in this process, before a local Dask
    cluster starts, when they are not cached: the workers then load them from the shared cache
    (:func:`voltarm.kernels.cache_dir`) instead of each compiling them at once on its first
    point. On two cores (:mod:`voltarm.compile_ahead`, for the command line's studies and
    for ``voltarm.study`` and ``voltarm.tune`` alike). A point that does not build (a bad
    setting) is left to the workers to record."""
    from voltarm.compile_ahead import filling
    from voltarm.config import load_config
    from voltarm.errors import VoltarmError
    from voltarm.experiment import Experiment

    if kernels_cached():
        return
    log("compiling the simulation kernels once, before the workers start (first run only)")
    # a point the sweep will refuse, or whose run stops, compiles nothing more: its error is
    # recorded by the sweep itself, so it is not raised here
    with contextlib.suppress(VoltarmError), filling():  # on two cores, as a first run
        exp = Experiment.build(load_config(config, updates={**updates, "duration": 0.005}))
        exp.run()
