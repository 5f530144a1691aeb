"""A first run compiles on two cores (issue 19, item 7): :mod:`voltarm.compile_ahead` starts
one worker process that compiles the plant's period and then its rows into voltarm's numba
cache while the command compiles the controller's tick, and the command loads them from there.

Everything is real: numba compiles voltarm's kernels, the worker is ``python -c`` of
``compile_ahead.boot()``, the first run is the command line in a child process on empty
caches.
Which process compiled what is read from numba's own compile events (``numba:compile``, sent
only when a kernel is compiled, not when it is loaded from the cache), through a
``sitecustomize`` module that the children (the command and its worker) import at start-up.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numba import typeof

import voltarm.compile_ahead as ahead
from conftest import CONFIGS, ROOT
from test_numba_cache import _index_files
from voltarm.kernels import _sources_digest
from voltarm.kernels.amplifier import amplifier_into

SRC = ROOT / "src"
#: The two kernels the worker compiles, in its order, as it names them.
PERIOD = "voltarm.kernels.plant.advance_period_into"
ROWS = "voltarm.kernels.lumped.plant_rows"
AMPLIFIER = "voltarm.kernels.amplifier.amplifier_into"

#: Imported at start-up by every child Python given ``PYTHONPATH=<its folder>``: in the
#: command (``-m voltarm.cli``) and its worker (``-c`` of ``compile_ahead.boot()``), one line per
#: kernel numba compiles, ``<role> <module>.<qualname>``, appended to
#: ``$VOLTARM_TEST_COMPILE_LOG``; and, when the command ends, how often it loaded the two
#: kernels from the cache (``<role>-loaded <name> <hits> <misses>``).
SITECUSTOMIZE = """
import os
import sys

_LOG = os.environ.get("VOLTARM_TEST_COMPILE_LOG")
_ARGV = getattr(sys, "orig_argv", [])
_ROLE = ("worker" if any("voltarm.compile_ahead" in a for a in _ARGV)
         else "main" if "voltarm.cli" in _ARGV else "")


def _write(line):
    with open(_LOG, "a") as fh:
        fh.write(line + "\\n")


if _LOG and _ROLE:
    import atexit

    from numba.core import event

    class _Listener(event.Listener):
        def on_start(self, ev):
            func = ev.data["dispatcher"].py_func
            _write(f"{_ROLE} {func.__module__}.{func.__qualname__}")

        def on_end(self, ev):
            pass

    event.register("numba:compile", _Listener())

    def _loaded():
        for module, name in (("voltarm.kernels.plant", "advance_period_into"),
                             ("voltarm.kernels.lumped", "plant_rows")):
            kernel = getattr(sys.modules.get(module), name, None)
            if kernel is not None:
                stats = kernel.stats
                _write(f"{_ROLE}-loaded {module}.{name} {stats.cache_hits.total()} "
                       f"{stats.cache_misses.total()}")

    if _ROLE == "main":
        atexit.register(_loaded)
"""


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", ahead.SWITCH)}
    given = [env["PYTHONPATH"]] if env.get("PYTHONPATH") else []  # no empty entry (it would
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), *given])  # be the current folder)
    env.update(extra)
    return env


# --- a first run on empty caches, with and without the worker ------------------------------


@dataclass
class FirstRun:
    """A first run of ``voltarm run`` on fresh numba and URDF caches."""

    numba: Path  #: NUMBA_CACHE_DIR.
    out: Path  #: --out.
    compiled: dict[str, list[str]]  #: Per role ("main", "worker"): the kernels it compiled.
    loaded: dict[str, tuple[int, int]]  #: The command's cache hits and misses per kernel.
    seconds: float

    @property
    def cache(self) -> Path:
        """voltarm's cache root in it."""
        return self.numba / f"voltarm-{_sources_digest()}"

    def records(self) -> dict[str, Any]:
        """The run folder's ``results.npz``: each array, and ``meta`` as its JSON."""
        (folder,) = self.out.iterdir()
        with np.load(folder / "results.npz") as npz:
            arrays: dict[str, Any] = {key: npz[key] for key in npz.files}
        arrays["meta"] = json.loads(str(arrays["meta"]))
        return arrays


def _first_run(folder: Path, ahead_switch: str | None, *sets: str) -> FirstRun:
    folder.mkdir()
    site = folder / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
    log = folder / "compiled.log"
    extra = {"NUMBA_CACHE_DIR": str(folder / "numba"), "VOLTARM_URDF_CACHE": str(folder / "urdf"),
             "VOLTARM_TEST_COMPILE_LOG": str(log), "OPENBLAS_NUM_THREADS": "1"}  # fmt: skip
    if ahead_switch is not None:
        extra[ahead.SWITCH] = ahead_switch
    env = _env(**extra)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env["PYTHONPATH"]])
    out = folder / "runs"
    args = [sys.executable, "-m", "voltarm.cli", "run", str(CONFIGS / "scara_sim1.yaml"),
            "--out", str(out), "--quiet", "--no-figures", "--no-playback",
            "--set", "duration=0.2", *sets]  # fmt: skip
    t0 = time.perf_counter()
    res = subprocess.run(args, capture_output=True, text=True, env=env, timeout=280, cwd=folder)
    seconds = time.perf_counter() - t0
    assert res.returncode == 0, res.stderr
    assert "status:     completed" in res.stdout.splitlines()
    assert "Traceback" not in res.stderr
    compiled: dict[str, list[str]] = {"main": [], "worker": []}
    loaded: dict[str, tuple[int, int]] = {}
    for line in log.read_text().splitlines():
        role, name, *counts = line.split()
        if role == "main-loaded":
            loaded[name] = (int(counts[0]), int(counts[1]))
        else:
            compiled[role].append(name)
    return FirstRun(folder / "numba", out, compiled, loaded, seconds)


@pytest.fixture(scope="module")
def first_run(tmp_path_factory: pytest.TempPathFactory) -> FirstRun:
    """Simulation 1 (0.2 s of it) on empty caches, the worker on (as a user's first run)."""
    return _first_run(tmp_path_factory.mktemp("ahead") / "on", None)


@pytest.mark.slow
def test_a_first_run_compiles_the_period_and_the_rows_in_the_worker_with_the_same_records(
    first_run: FirstRun, tmp_path: Path
) -> None:
    """The worker compiles the plant's period and then its rows, the command compiles neither
    and loads both from the cache; without the worker the command compiles them itself, and
    the records are the same to the bit."""
    with_worker = first_run
    main, worker = with_worker.compiled["main"], with_worker.compiled["worker"]
    assert PERIOD in worker and ROWS in worker, worker
    assert worker.index(PERIOD) < worker.index(ROWS)  # the period first: the loop waits for it
    assert PERIOD not in main and ROWS not in main, main
    # the command compiled the rest itself (the listener works there): the tick and the loop
    assert "voltarm.control.fuzzy_task_space.fuzzy_tick" in main
    assert "voltarm.kernels.loop.closed_loop" in main
    assert not set(worker) & {"voltarm.kernels.loop.closed_loop",
                              "voltarm.control.fuzzy_task_space.fuzzy_tick"}  # fmt: skip
    # ... and loaded the worker's kernels from the cache: the period into the loop, the rows
    # for the record's psi
    assert with_worker.loaded[PERIOD][0] >= 1 and with_worker.loaded[ROWS][0] >= 1
    assert with_worker.loaded[PERIOD][1] == with_worker.loaded[ROWS][1] == 0
    for stem in ("plant.advance_period_into", "lumped.plant_rows"):
        (index,) = _index_files(with_worker.cache, stem)
        assert list(index.parent.glob(index.name.removesuffix(".nbi") + ".*.nbc"))

    without = _first_run(tmp_path / "off", "0")
    assert without.compiled["worker"] == []  # no worker started
    assert PERIOD in without.compiled["main"] and ROWS in without.compiled["main"]
    assert without.loaded[PERIOD] == (0, 1) and without.loaded[ROWS] == (0, 1)

    ours, theirs = with_worker.records(), without.records()
    assert set(ours) == set(theirs) and {"q", "I", "v", "psi", "final_state"} <= set(ours)
    meta_ours, meta_theirs = ours.pop("meta"), theirs.pop("meta")
    for key, array in ours.items():
        other = theirs[key]
        assert array.dtype == other.dtype and array.shape == other.shape, key
        assert array.tobytes() == other.tobytes(), key  # to the bit (NaN too)
    assert meta_ours["ticks"] == 200 and meta_ours["status"] == "completed"
    for meta in (meta_ours, meta_theirs):  # the one entry that differs: the loop's wall time
        del meta["wall_time_s"]
    assert meta_ours == meta_theirs


@pytest.mark.slow
def test_a_damaged_index_of_the_loop_is_set_aside_on_a_run_with_the_worker(
    first_run: FirstRun, tmp_path: Path
) -> None:
    """A garbage index of the closed loop (whose index ``_compile_ahead`` reads first) means
    the one-line warning and compiling the loop again, as it does with the worker off."""
    numba = tmp_path / "numba"
    shutil.copytree(first_run.numba, numba)
    (index,) = _index_files(numba, "loop.closed_loop")
    index.write_bytes(b"\x09 not a pickle" + os.urandom(32))
    args = [sys.executable, "-m", "voltarm.cli", "run", str(CONFIGS / "scara_sim1.yaml"),
            "--out", str(tmp_path / "runs"), "--quiet", "--no-figures", "--no-playback",
            "--set", "duration=0.2"]  # fmt: skip
    env = _env(NUMBA_CACHE_DIR=str(numba), VOLTARM_URDF_CACHE=str(tmp_path / "urdf"))
    res = subprocess.run(args, capture_output=True, text=True, env=env, timeout=280)
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
    assert res.returncode == 0
    assert "voltarm: warning: damaged numba cache files in " in res.stderr
    assert index.with_name(index.name + ".damaged").is_file()


# --- the worker's failure is harmless -------------------------------------------------------


def test_the_worker_names_what_it_compiled_and_stops_at_a_kernel_that_does_not_exist(
    tmp_path: Path,
) -> None:
    """The worker (``python -c`` of ``compile_ahead.boot()``) fed a payload by hand: the real
    kernel is compiled into the cache and named; the name of no kernel makes it fail, without
    a line for it."""
    arrays = (typeof(np.zeros(2)),) * 3
    bogus = "voltarm.kernels.amplifier.no_such_kernel"
    payload = pickle.dumps([(AMPLIFIER, arrays), (bogus, arrays)])
    res = subprocess.run([sys.executable, "-c", ahead.boot()], input=payload,
                         capture_output=True, env=_env(NUMBA_CACHE_DIR=str(tmp_path)),
                         timeout=300)  # fmt: skip
    assert res.returncode != 0
    assert b"no_such_kernel" in res.stderr  # an AttributeError's traceback, its own stderr
    assert res.stdout.decode().splitlines() == [AMPLIFIER]
    assert _index_files(tmp_path, "amplifier.amplifier_into")


def test_wait_for_returns_at_once_when_the_worker_ended_without_the_kernel(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A worker whose kernel cannot be compiled (arrays' code for scalars) ends in an error;
    :func:`wait_for` then returns as soon as it has ended, not after ``WAIT_LIMIT_S``."""
    monkeypatch.delenv(ahead.SWITCH, raising=False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # the worker's cache, not the user's
    scalars = (1.0, 2.0, 3.0)  # amplifier_into indexes v.shape: a typing error in numba
    assert ahead.needs_compiling(amplifier_into, scalars)
    with ahead.enabled():
        assert ahead.start([(amplifier_into, scalars)])
        worker = ahead._STATE["worker"]
        t0 = time.perf_counter()
        ahead.wait_for(amplifier_into, timeout=ahead.WAIT_LIMIT_S / 5)
        waited = time.perf_counter() - t0
        assert worker.done[AMPLIFIER].is_set()  # set because the worker ended
        assert worker.process.wait(timeout=10) > 0  # it failed (not killed)
    assert waited < ahead.WAIT_LIMIT_S / 20, waited
    assert ahead.needs_compiling(amplifier_into, scalars)  # nothing claims it compiled
    assert not ahead.wanted()


def test_wait_for_returns_at_once_without_a_worker_or_without_such_a_job() -> None:
    """No worker: at once (the command compiles the kernel itself on its first call)."""
    t0 = time.perf_counter()
    ahead.wait_for(amplifier_into, timeout=30.0)
    assert time.perf_counter() - t0 < 1.0


# --- when a worker may start, and its end with the command -----------------------------------


def test_a_worker_is_wanted_only_within_enabled_and_not_when_switched_off(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``wanted()``: False outside :func:`enabled` and with ``VOLTARM_COMPILE_AHEAD=0``, True
    within it otherwise (the cache folder of the tests can be written)."""
    monkeypatch.delenv(ahead.SWITCH, raising=False)
    assert not ahead.wanted()
    with ahead.enabled():
        assert ahead.wanted()
        monkeypatch.setenv(ahead.SWITCH, "0")
        assert not ahead.wanted()
        monkeypatch.setenv(ahead.SWITCH, "1")
        assert ahead.wanted()
    assert not ahead.wanted()
    monkeypatch.setenv(ahead.SWITCH, "0")
    with ahead.enabled():
        assert not ahead.wanted()
        assert not ahead.start([(amplifier_into, (1.0, 2.0, 3.0))])  # nothing starts
        assert ahead._STATE["worker"] is None


def test_start_outside_enabled_starts_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """A library call (no command line): no worker, whatever the cache lacks."""
    monkeypatch.delenv(ahead.SWITCH, raising=False)
    assert ahead.needs_compiling(amplifier_into, (1.0, 2.0, 3.0))
    assert not ahead.start([(amplifier_into, (1.0, 2.0, 3.0))])
    assert ahead._STATE["worker"] is None


def test_leaving_enabled_stops_a_running_worker(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The command ends while its worker compiles: the worker is killed (not left running),
    and a second one may start in the next command."""
    monkeypatch.delenv(ahead.SWITCH, raising=False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # the worker's cache, not the user's
    f32 = (np.zeros(2, dtype=np.float32),) * 3  # a signature this process never compiles
    assert ahead.needs_compiling(amplifier_into, f32)
    with ahead.enabled():
        assert ahead.start([(amplifier_into, f32)])
        worker = ahead._STATE["worker"]
        assert worker.process.poll() is None  # still importing numba and voltarm
        assert not ahead.wanted()  # one worker at a time
    assert worker.process.poll() == -signal.SIGKILL  # killed, it did not finish
    assert ahead._STATE["worker"] is None and not ahead.wanted()
    assert not _index_files(tmp_path, "amplifier.amplifier_into")
    with ahead.enabled():
        assert ahead.wanted()


def test_only_the_outermost_enabled_stops_the_worker(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``enabled()`` nests (``warmup`` inside a command, say): leaving an inner one leaves the
    worker running; leaving the outermost stops it."""
    monkeypatch.delenv(ahead.SWITCH, raising=False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    f32 = (np.zeros(3, dtype=np.float32),) * 3
    with ahead.enabled():
        with ahead.enabled():
            assert ahead.start([(amplifier_into, f32)])
            worker = ahead._STATE["worker"]
        assert ahead._STATE["worker"] is worker and worker.process.poll() is None
    assert worker.process.poll() is not None and ahead._STATE["worker"] is None


def test_the_worker_does_not_import_from_the_current_folder(tmp_path: Path) -> None:
    """A ``pickle.py`` in the folder the command runs in is not what the worker imports
    (``python -m`` and ``-c`` put the current folder first on the import path)."""
    (tmp_path / "pickle.py").write_text("import sys\nsys.stdout.write('HIJACKED\\n')\n")
    payload = pickle.dumps([(AMPLIFIER, (typeof(np.zeros(2)),) * 3)])
    res = subprocess.run([sys.executable, "-c", ahead.boot()], input=payload, cwd=tmp_path,
                         capture_output=True, env=_env(NUMBA_CACHE_DIR=str(tmp_path / "nc")),
                         timeout=300)  # fmt: skip
    assert b"HIJACKED" not in res.stdout, res.stdout
    assert res.returncode == 0, res.stderr.decode()[-2000:]
    assert res.stdout.decode().splitlines() == [AMPLIFIER]


def test_a_worker_that_does_not_answer_in_time_is_stopped(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``wait_for`` past its limit gives the worker up: it is killed, and the next wait (the
    rows after the period, say) returns at once instead of waiting its own limit."""
    monkeypatch.delenv(ahead.SWITCH, raising=False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    i64 = (np.zeros(2, dtype=np.int64),) * 3  # compiled nowhere yet: seconds of work
    with ahead.enabled():
        assert ahead.start([(amplifier_into, i64)])
        worker = ahead._STATE["worker"]
        start = time.perf_counter()
        ahead.wait_for(amplifier_into, timeout=0.05)
        assert worker.process.poll() is not None and ahead._STATE["worker"] is None
        ahead.wait_for(amplifier_into)  # no worker: at once
        assert time.perf_counter() - start < 5.0


@pytest.fixture
def worker_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh numba cache for the worker (not the user's), the switch unset."""
    monkeypatch.delenv(ahead.SWITCH, raising=False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    return tmp_path


def _start_worker(dtype: Any) -> Any:
    """A worker started on ``amplifier_into`` for arrays of ``dtype`` (a signature this
    process never compiles): its handle."""
    assert ahead.start([(amplifier_into, (np.zeros(2, dtype=dtype),) * 3)])
    return ahead._STATE["worker"]


def test_wait_all_returns_when_every_kernel_of_the_worker_is_in_the_cache(
    worker_cache: Path,
) -> None:
    """``voltarm warmup`` waits for the worker's last kernel (a run that does not call it would
    otherwise stop the worker before it is written)."""
    with ahead.enabled():
        worker = _start_worker(np.uint8)
        ahead.wait_all()
        assert worker.done[AMPLIFIER].is_set()
    assert worker.process.wait(timeout=30) == 0  # it finished: not killed on leaving
    assert _index_files(worker_cache, "amplifier.amplifier_into")


def test_no_worker_on_one_core_nor_for_types_it_cannot_be_handed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """On one core a worker would only compete with the command; types that cannot be pickled
    (a named tuple defined in a function) are compiled here: ``start`` says no and raises
    nothing."""
    from typing import NamedTuple

    monkeypatch.delenv(ahead.SWITCH, raising=False)
    with ahead.enabled():
        assert ahead.wanted()
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
        assert not ahead.wanted()
        monkeypatch.undo()
        monkeypatch.delenv(ahead.SWITCH, raising=False)

        class Local(NamedTuple):
            a: np.ndarray

        def kernel_args() -> tuple[Any, ...]:
            return (Local(np.zeros(2)),) * 3

        assert ahead.needs_compiling(amplifier_into, kernel_args())
        assert not ahead.start([(amplifier_into, kernel_args())])
        assert ahead._STATE["worker"] is None


def test_filling_lets_the_worker_finish_before_it_stops_it(worker_cache: Path) -> None:
    """``filling()`` (``voltarm warmup``, a study before its workers): leaving it waits for
    the worker's kernels, where leaving ``enabled()`` would kill it (the test above)."""
    with ahead.filling():
        worker = _start_worker(np.int32)
        assert worker.process.poll() is None
    assert worker.process.returncode == 0  # it finished, not killed
    assert _index_files(worker_cache, "amplifier.amplifier_into")
