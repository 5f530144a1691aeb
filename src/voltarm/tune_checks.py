"""A tuning's inputs checked before Optuna uses them: the sampler's seed, the objective's
weights, and the ``study.journal`` (repaired or refused).

Optuna's journal file holds one JSON object per line, appended whole. A process killed while it
appends (kill -9, a full disk) leaves a last line without its newline; the next append is then
glued onto it, and that line, and so every later tuning in the folder, failed to load.
:func:`repair_journal` cuts such a partial last line off (with a one-line warning: it is an
entry that was never finished) and refuses, in one line, a journal whose complete lines are not
all JSON objects (damaged otherwise: it is not guessed at).
"""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from voltarm.cli_args import SEED_END
from voltarm.errors import ConfigError, TuneError
from voltarm.safe_yaml import load_json


def check_options(seed: int, weights: dict[str, float]) -> None:
    """Refuse a seed the sampler cannot take and objective weights that are not finite and
    >= 0 (``--saturation-weight nan`` scored every trial as the penalty and wrote a
    ``tuned.yaml`` anyway).

    Args:
        seed: The sampler's seed.
        weights: Option name -> its value.

    Raises:
        ConfigError: Naming the option and its valid range.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_END:
        raise ConfigError(f"--seed {seed!r}: give a whole number from 0 to {SEED_END - 1}")
    for option, value in weights.items():
        if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise ConfigError(f"{option} {value!r}: give a finite number >= 0")


def _lock(path: Path) -> Any:
    """The lock Optuna's journal backend takes around its appends (optuna 3.x and 4+)."""
    try:
        from optuna.storages.journal import JournalFileSymlinkLock
    except ImportError:  # optuna < 4
        from optuna.storages import JournalFileSymlinkLock
    return JournalFileSymlinkLock(str(path))


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def repair_journal(path: Path, warn: Callable[[str], None] = _stderr) -> None:
    """Cut a partial last line off ``path`` (warning through ``warn``, default stderr) and
    check that every complete line is a JSON object; nothing if the file does not exist.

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


@contextlib.contextmanager
def journal_errors(path: Path) -> Iterator[None]:
    """Optuna's errors on a journal whose entries are JSON but not a study's (a key or a type
    it does not expect) as one :class:`TuneError` line."""
    try:
        yield
    except (KeyError, ValueError, TypeError, AttributeError, IndexError) as exc:
        reason = " ".join(str(exc).split())[:200]
        raise TuneError(
            f"{path}: not a study voltarm can resume ({type(exc).__name__}: {reason}); move it "
            "away to start again, or give another --out or --name"
        ) from exc
