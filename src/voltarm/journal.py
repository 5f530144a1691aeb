"""Checking and repairing a tuning's ``study.journal`` before Optuna reads it.

Optuna's journal file holds one JSON object per line, appended whole. A process killed while it
appends (kill -9, a full disk) leaves a last line without its newline; the next append is then
glued onto it, and that line, and so every later tuning in the folder, failed to load.
:func:`repair_journal` cuts such a partial last line off (with a one-line warning: it is an
entry that was never finished) and refuses, in one line, a journal whose complete lines are not
all JSON objects (damaged otherwise: it is not guessed at).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from voltarm.errors import TuneError
from voltarm.safe_yaml import load_json


def _lock(path: Path) -> Any:
    """The lock Optuna's journal backend takes around its appends (optuna 3.x and 4+)."""
    try:
        from optuna.storages.journal import JournalFileSymlinkLock
    except ImportError:  # optuna < 4
        from optuna.storages import JournalFileSymlinkLock
    return JournalFileSymlinkLock(str(path))


def repair_journal(path: Path, warn: Callable[[str], None]) -> None:
    """Cut a partial last line off ``path`` (warning through ``warn``) and check that every
    complete line is a JSON object; nothing if the file does not exist.

    Raises:
        TuneError: If a complete line is not a JSON object (or is nested too deeply).
    """
    if not path.is_file():
        return
    lock = _lock(path)
    lock.acquire()  # no append of a live tuning is cut half-way
    try:
        data = path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end < len(data):
            with path.open("r+b") as fh:
                fh.truncate(end)
            warn(
                f"voltarm: warning: {path} ended in a partial entry ({len(data) - end} bytes, "
                "from a write that was interrupted); it is cut back to its last complete entry"
            )
        for number, line in enumerate(data[:end].splitlines(), start=1):
            entry = load_json(line, f"{path} line {number}", TuneError)
            if not isinstance(entry, dict):
                raise TuneError(f"{path} line {number}: not a journal entry (a JSON object)")
    except TuneError as exc:
        raise TuneError(
            f"{exc}; the journal is damaged: move it away to start the tuning again, or give "
            "another --out or --name"
        ) from None
    finally:
        lock.release()
