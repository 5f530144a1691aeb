"""Compiling a first run's kernels on two cores: a worker process that fills numba's cache.

Numba compiles one kernel at a time in a process (its compiler holds a lock), and a first run
on a new machine compiles kernels that do not need each other's code: the controller's tick,
the plant's sampling period and the plant's rows (the record's ``psi``). :func:`start` hands
some of them to one worker process (:func:`_work`, a new Python), which compiles them
in order into voltarm's numba cache (:mod:`voltarm.numba_cache`) while this process compiles
the others; :func:`wait_for` waits until the worker has written a kernel, whose first call
here then loads it from the cache instead of compiling it.

Nothing depends on the worker: if it cannot start, fails, is killed or compiled for other
types, this process compiles what it calls itself, as it would without it. The worker runs only
within :func:`enabled` (the command line's ``run`` and ``check``) or :func:`filling`
(``voltarm warmup``, a study's compilation before its workers start), for kernels the cache
does not hold, on two cores or more, and with a cache folder that can be written; it is stopped
when the command ends (or this process exits). ``VOLTARM_COMPILE_AHEAD=0`` turns it off.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import pickle
import subprocess
import sys
import threading
from collections.abc import Iterator, Sequence
from typing import Any

#: How long :func:`wait_for` waits for the worker at most [s] (it then compiles here).
WAIT_LIMIT_S = 600.0
#: The variable that turns the worker off (``0``).
SWITCH = "VOLTARM_COMPILE_AHEAD"

#: The worker's start (``python -c``): without the current folder on its import path (``-m``
#: and ``-c`` put it first, unless ``PYTHONSAFEPATH``, so that a ``pickle.py`` there would be
#: imported and run), and with the folder this voltarm is imported from last on it (for a
#: process that found voltarm on a path of its own making).
_BOOT = (
    "import sys\n"
    "if not getattr(sys.flags, 'safe_path', False): del sys.path[0]\n"
    "if {root!r} not in sys.path: sys.path.append({root!r})\n"
    "from voltarm.compile_ahead import _work\n"
    "sys.exit(_work())\n"
)

_STATE: dict[str, Any] = {"depth": 0, "worker": None}


@contextlib.contextmanager
def enabled() -> Iterator[None]:
    """Within: :func:`start` may start a worker (the command line's ``run`` and ``check``;
    :func:`filling`). Re-entrant: leaving the outermost stops a worker still compiling (what
    it wrote stays in the cache)."""
    _STATE["depth"] += 1
    try:
        yield
    finally:
        _STATE["depth"] -= 1
        if _STATE["depth"] == 0:  # the outermost: its worker stops
            _stop()


@contextlib.contextmanager
def filling() -> Iterator[None]:
    """:func:`enabled`, where the cache is the point and not only the run in it
    (``voltarm warmup``, a study's compilation before its workers): on a normal exit, every
    kernel of the worker is waited for (:func:`wait_all`) before it would be stopped."""
    with enabled():
        yield
        wait_all()


def _stop() -> None:
    worker, _STATE["worker"] = _STATE["worker"], None
    if worker is not None:
        worker.stop()


def wanted() -> bool:
    """Whether a worker may be started: within :func:`enabled`, ``VOLTARM_COMPILE_AHEAD`` is
    not ``0``, no worker runs yet, this process may run on two cores or more, and the cache
    folder can be written."""
    from voltarm.numba_cache import usable

    return (
        _STATE["depth"] > 0
        and os.environ.get(SWITCH, "1") != "0"
        and _STATE["worker"] is None
        and _cores() >= 2
        and usable()
    )


def boot() -> str:
    """The worker's ``python -c`` program (:data:`_BOOT` for this voltarm)."""
    return _BOOT.format(root=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on Linux
        return os.cpu_count() or 1


def _types(args: Sequence[Any]) -> tuple[Any, ...]:
    from numba import typeof

    return tuple(typeof(a) for a in args)


def _name(kernel: Any) -> str:
    return f"{kernel.py_func.__module__}.{kernel.py_func.__qualname__}"


def needs_compiling(kernel: Any, args: Sequence[Any]) -> bool:
    """Whether calling ``kernel`` (a numba dispatcher of voltarm's) with ``args`` would compile
    it: neither this process nor the cache has it for their types."""
    from voltarm.numba_cache import cached

    return not cached(kernel, _types(args))


class _Worker:
    """The worker process and the kernels it has written (a reader thread follows its
    output: one line per kernel compiled)."""

    def __init__(self, jobs: Sequence[tuple[Any, Sequence[Any]]]) -> None:
        names = [_name(kernel) for kernel, _ in jobs]
        self.done = {name: threading.Event() for name in names}
        payload = pickle.dumps(
            [(name, _types(args)) for name, (_, args) in zip(names, jobs, strict=True)]
        )
        self.process = subprocess.Popen(
            [sys.executable, "-c", boot()],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        assert self.process.stdin is not None
        with contextlib.suppress(OSError):
            self.process.stdin.write(payload)
            self.process.stdin.close()
        threading.Thread(target=self._follow, daemon=True).start()

    def _follow(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            event = self.done.get(line.decode(errors="replace").strip())
            if event is not None:
                event.set()
        self.process.wait()
        for event in self.done.values():  # ended: nothing more will come
            event.set()

    def stop(self) -> None:
        """Kill the worker, unless it has compiled everything (it is then ending)."""
        if all(event.is_set() for event in self.done.values()):
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(timeout=5)
        if self.process.poll() is None:
            self.process.kill()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(timeout=5)


def start(jobs: Sequence[tuple[Any, Sequence[Any]]]) -> bool:
    """Compile the kernels of ``jobs`` (``(dispatcher, example arguments)``, voltarm's kernels
    with voltarm's types) in a worker process, in order, those the cache does not hold; whether
    a worker started (:func:`wanted`, and something to compile)."""
    if not wanted():
        return False
    try:
        todo = [(kernel, args) for kernel, args in jobs if needs_compiling(kernel, args)]
        worker = _Worker(todo) if todo else None
    except Exception:  # types numba or pickle cannot carry, no process: compiled here instead
        return False
    if worker is None:
        return False
    _STATE["worker"] = worker
    return True


def wait_for(kernel: Any, timeout: float = WAIT_LIMIT_S) -> None:
    """Wait until the worker has compiled ``kernel`` (or ended); at once when it has no such
    job. After ``timeout`` the worker is stopped (later waits return at once)."""
    worker = _STATE["worker"]
    event = None if worker is None else worker.done.get(_name(kernel))
    if event is not None and not event.wait(timeout):
        _stop()  # a worker that hangs is given up: what it has not written is compiled here


def wait_all(timeout: float = WAIT_LIMIT_S) -> None:
    """Wait until the worker has compiled all its kernels (or ended): before leaving
    :func:`enabled` where the cache is the point (``voltarm warmup``), not only the run."""
    worker = _STATE["worker"]
    for kernel_name in [] if worker is None else list(worker.done):
        if not worker.done[kernel_name].wait(timeout):
            _stop()
            return


def compile_here(kernel: Any, args: Sequence[Any]) -> None:
    """Compile ``kernel`` for the types of ``args`` in this process (or load it from the
    cache), as its first call from compiled code would."""
    kernel.compile(_types(args))


atexit.register(_stop)  # a worker outlives no process that started it


def _work() -> int:
    """The worker: compile the kernels pickled on stdin, saying each one's name when done
    (importing a kernel's module installs voltarm's numba cache first: ``voltarm.kernels``)."""
    import importlib

    jobs = pickle.loads(sys.stdin.buffer.read())
    for name, types in jobs:
        module, _, qualname = name.rpartition(".")
        kernel = getattr(importlib.import_module(module), qualname)
        kernel.compile(types)
        print(name, flush=True)
    return 0
