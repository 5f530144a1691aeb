"""A tuning's storage: Optuna's journal in ``study.journal``, opened, checked and repaired.

The study is Optuna's, in a journal file (:func:`journal_storage`); its user attributes keep the
problem it solves (config, ``--set``, parameters, scenarios, objective options and the content
of every file the trials read) and a fingerprint of it, so that a rerun in the same folder
resumes only the same problem (:func:`open_study`). Trials left running by an interrupted
session are marked failed and enqueued again.

Optuna's journal file holds one JSON object per line, appended whole. A process killed while it
appends (kill -9, a full disk) leaves a last line without its newline; the next append is then
glued onto it, and that line, and so every later tuning in the folder, failed to load.
:func:`repair_journal` cuts such a partial last line off (with a one-line warning: it is an
entry that was never finished) and refuses, in one line, a journal whose complete lines are not
all JSON objects (damaged otherwise: it is not guessed at); :func:`journal_errors` turns
Optuna's errors on a journal of JSON entries that are not a study's into one line too.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import sys
import warnings
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from voltarm.cli_args import SEED_END
from voltarm.errors import TuneError
from voltarm.safe_yaml import load_json
from voltarm.studies.identity import changed_files

if TYPE_CHECKING:
    import optuna

#: The journal's file in a tuning's folder (it marks the folder as a tuning's).
JOURNAL = "study.journal"
#: Name of the study in the journal.
STUDY_NAME = "voltarm-tune"
#: Trials the TPE sampler draws at random (after the starting config) before it models them.
STARTUP_TRIALS = 10


def journal_storage(path: Path) -> Any:
    """A journal storage in one file, on optuna 3.x and 4+."""
    import optuna

    try:
        from optuna.storages.journal import JournalFileBackend
    except ImportError:  # optuna < 4
        from optuna.storages import JournalFileStorage as JournalFileBackend
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.JournalStorage(JournalFileBackend(str(path)))


def fingerprint(problem: Mapping[str, Any]) -> str:
    """A short hash of a tuning's problem."""
    text = json.dumps(problem, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def open_study(
    folder: Path, problem: dict[str, Any], first: Mapping[str, Any], seed: int
) -> optuna.Study:
    """The study of ``folder``'s journal with its TPE sampler: created (its first trial the
    Optuna parameters ``first``, the config's own values) or loaded, checked to be the same
    problem; trials left running by an interrupted session are marked failed and enqueued
    again. The sampler's seed is ``seed`` plus the trials already in the study, so that a
    resumed study does not repeat its first samples.

    Raises:
        TuneError: If the journal holds a study of a different problem (naming what changed).
    """
    import optuna
    from optuna.trial import TrialState

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = journal_storage(folder / JOURNAL)
    study = optuna.create_study(storage=storage, study_name=STUDY_NAME, load_if_exists=True,
                                direction="minimize")  # fmt: skip
    known = study.user_attrs.get("fingerprint")
    if known is None:
        study.set_user_attr("fingerprint", fingerprint(problem))
        study.set_user_attr("problem", json.loads(json.dumps(problem, default=str)))
        if not study.trials:
            study.enqueue_trial(dict(first), user_attrs={"start": True})
    elif known != fingerprint(problem):
        raise TuneError(
            f"{folder} holds a tuning of a different problem (changed: "
            f"{', '.join(_changed(problem, study.user_attrs.get('problem', {}))) or 'unknown'}); "
            "rerun with the same config, --set, --param, --scenario and objective options to "
            "resume it, or give another --out or --name"
        )
    for trial in study.trials:
        if trial.state == TrialState.RUNNING:
            study.tell(trial.number, state=TrialState.FAIL)
            study.enqueue_trial(dict(trial.params), user_attrs=dict(trial.user_attrs))
    with warnings.catch_warnings():  # multivariate TPE is experimental in optuna < 5
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(
            seed=(seed + len(study.trials)) % SEED_END, n_startup_trials=STARTUP_TRIALS,
            multivariate=True, constant_liar=True,
        )  # fmt: skip
    return optuna.load_study(study_name=STUDY_NAME, storage=storage, sampler=sampler)


def _changed(problem: Mapping[str, Any], old: Mapping[str, Any]) -> list[str]:
    """The parts of the problem that differ from the journal's (``old``); the files by name
    (a motor table, a URDF, a mesh edited in place)."""
    changed = [k for k in problem if json.dumps(problem[k], sort_keys=True, default=str)
               != json.dumps(old.get(k), sort_keys=True, default=str)]  # fmt: skip
    if "files" in changed:
        names = changed_files(old.get("files"), problem["files"])
        changed[changed.index("files")] = f"the content of {', '.join(names)}"
    return changed


def finished(study: optuna.Study) -> int:
    """The trials of the study that completed."""
    from optuna.trial import TrialState

    return sum(t.state == TrialState.COMPLETE for t in study.trials)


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
