"""Ctrl-C and SIGTERM as :class:`KeyboardInterrupt`, held while a record is put in place.

The ``voltarm`` command turns SIGINT and SIGTERM into :class:`KeyboardInterrupt` (a run keeps the
ticks it finished as a ``-failed`` folder). While a record is being put in place, from the end of
the simulation loop until the run folder has its final name, both are *held*: the handler notes
the signal and returns, and the interrupt is raised when the hold ends. Inside a
:func:`guarded` block, a signal that arrives after a first interrupt was raised is held in the
same way, so that a second Ctrl-C cannot interrupt the writing of the first one's record.

Holding is done in the handler (a flag), not by masking the signals: a process-directed signal
may be delivered to any thread that does not mask it (tqdm's monitor, zarr's I/O loop, ...), and
CPython then runs the Python handler in the main thread all the same. Where the handler is not
this module's (voltarm used as a library), :func:`hold` also masks the signals of the calling
thread, as before.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    """The module's one state (signals are process-wide)."""

    def __init__(self) -> None:
        self.depth = 0  # holds in force
        self.pending: int | None = None  # a signal that arrived while held
        self.after_first: int | None = None  # one that arrived after a first interrupt
        self.guards = 0  # guarded() blocks in force
        self.raised = False  # an interrupt was raised inside the guarded block
        self.masked: list[Any] = []  # previous thread masks of library-mode holds


_STATE = _State()


def _handler(signum: int, frame: Any) -> None:
    state = _STATE
    if state.depth > 0:  # held: acts when the hold ends
        state.pending = signum
        return
    if state.guards > 0 and state.raised:  # a second one: acts when the record is in place
        state.after_first = signum
        return
    if state.guards > 0:
        state.raised = True
    raise KeyboardInterrupt


def install() -> Callable[[], None]:
    """Make SIGINT and SIGTERM raise :class:`KeyboardInterrupt` (held while a record is put in
    place); return a function that restores the previous handlers. Does nothing outside the
    main thread (signals cannot be set there)."""
    previous: dict[int, Any] = {}
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    for sig in SIGNALS:
        try:
            previous[sig] = signal.signal(sig, _handler)
        except (ValueError, OSError):  # pragma: no cover - exotic platforms
            continue

    def restore() -> None:
        for sig, handler in previous.items():
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(sig, handler)

    return restore


def installed() -> bool:
    """Whether this module's handler is the one in force for both signals."""
    try:
        return all(signal.getsignal(sig) is _handler for sig in SIGNALS)
    except ValueError:  # pragma: no cover
        return False


def hold() -> None:
    """Start holding SIGINT and SIGTERM (nested holds count)."""
    state = _STATE
    state.depth += 1
    if not installed():
        try:
            state.masked.append(signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS))
        except (AttributeError, ValueError, OSError):
            state.masked.append(None)


def _end_hold() -> None:
    state = _STATE
    if state.depth == 0:
        return
    state.depth -= 1
    if state.masked:
        previous = state.masked.pop()
        if previous is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)  # a masked signal acts here


def release() -> None:
    """End one hold; when the last ends, a signal that arrived meanwhile raises now.

    Raises:
        KeyboardInterrupt: If SIGINT or SIGTERM arrived while held (and no hold is left).
    """
    state = _STATE
    _end_hold()
    if state.depth == 0 and state.pending is not None:
        state.pending = None
        if state.guards > 0:
            state.raised = True
        raise KeyboardInterrupt


@contextlib.contextmanager
def held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM inside the block; one that arrived acts when it ends."""
    hold()
    try:
        yield
    finally:
        release()


class Guard:
    """A hold that can be started once, from anywhere in a :func:`guarded` block (e.g. the
    simulation's last segment), and that the block ends."""

    def __init__(self) -> None:
        self.active = False

    def hold(self) -> None:
        """Start holding (once; later calls do nothing)."""
        if not self.active:
            self.active = True
            hold()


@contextlib.contextmanager
def guarded() -> Iterator[Guard]:
    """A block that puts a record in place: after a first interrupt inside it, later ones are
    held until the block ends; :meth:`Guard.hold` holds them all from then on. A signal held
    acts (raises :class:`KeyboardInterrupt`) when the block ends, unless the block is already
    ending by an interrupt."""
    state = _STATE
    guard = Guard()
    state.guards += 1
    interrupted = False
    try:
        yield guard
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        state.guards -= 1
        if guard.active:
            guard.active = False
            _end_hold()
        signum = state.pending if state.depth == 0 else None
        signum = signum or state.after_first
        if state.guards == 0:
            state.raised = False
            state.after_first = None
        if state.depth == 0:
            state.pending = None
        if signum is not None and not interrupted:
            raise KeyboardInterrupt
