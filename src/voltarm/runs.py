"""Run folders: each run writes a new folder, built aside and moved into place when complete.

A run folder holds ``config.yaml`` (the resolved experiment), ``results.npz`` (every recorded
signal), ``summary.json`` (metrics and status), ``figures/`` and, where enabled, ``playback.html``.
It is assembled in a hidden temporary folder next to its destination and renamed into place as a
whole, so an earlier run is never overwritten and an interrupted run never leaves a half-written
folder under a run's name. A run that fails is written too, with ``"status": "failed"``, under a
name ending in ``-failed``.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

import yaml

from voltarm.analysis.metrics import json_safe
from voltarm.errors import RunDirectoryError
from voltarm.sim import SimResult

RESULTS = "results.npz"
SUMMARY = "summary.json"
CONFIG = "config.yaml"
FIGURES = "figures"
PLAYBACK = "playback.html"


def write_folder(
    parent: str | Path, base: str, fill: Callable[[Path], None], stamp: bool = True
) -> Path:
    """Build a folder aside (hidden, in ``parent``), let ``fill`` write into it, then move it
    into place as ``<base>_<YYYYmmdd-HHMMSS>[_N]`` (or ``<base>[_N]``) without ever replacing
    an existing folder. On any error the partial folder is removed.

    Raises:
        RunDirectoryError: If the folder cannot be written.
    """
    parent = Path(parent)
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{base}.", suffix=".partial", dir=parent))
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; a run folder is an ordinary one
    except OSError as exc:
        raise RunDirectoryError(f"cannot create a folder in {str(parent)!r}: {exc}") from exc
    try:
        fill(tmp)
        name = f"{base}_{datetime.now().strftime('%Y%m%d-%H%M%S')}" if stamp else base
        for i in range(1000):
            final = parent / (name if i == 0 else f"{name}_{i}")
            if final.exists():
                continue
            try:
                os.rename(tmp, final)  # fails if another run took the name meanwhile
            except OSError:
                continue
            return final
        raise RunDirectoryError(f"no free folder name for {name!r} in {str(parent)!r}")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_run(
    parent: str | Path,
    name: str,
    result: SimResult,
    config: dict[str, Any],
    summary: dict[str, Any],
    extras: Callable[[Path], None] | None = None,
    failed: bool = False,
) -> Path:
    """Write a complete run folder under ``parent`` and return its path.

    Args:
        parent: Folder that holds the runs (created if needed).
        name: Experiment name; the folder is ``<name>_<YYYYmmdd-HHMMSS>[-failed][_N]``.
        result: The record.
        config: The resolved experiment, as a mapping.
        summary: Metrics and status.
        extras: Called with the temporary folder to add figures, playback, ...
        failed: Mark the folder name as a failed run.

    Raises:
        RunDirectoryError: If the folder cannot be written.
    """

    def fill(tmp: Path) -> None:
        (tmp / CONFIG).write_text(yaml.safe_dump(config, sort_keys=False))
        result.save(tmp / RESULTS)
        (tmp / SUMMARY).write_text(json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n")
        if extras is not None:
            extras(tmp)

    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return write_folder(parent, f"{name}_{stamp}" + ("-failed" if failed else ""), fill, False)


def load_run(folder: str | Path) -> tuple[SimResult, dict[str, Any]]:
    """The result and summary of a run folder.

    Raises:
        RunDirectoryError: If the folder is not a run, or its results are missing.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise RunDirectoryError(f"{str(folder)!r} is not a folder")
    if not (folder / SUMMARY).is_file() and not (folder / RESULTS).is_file():
        raise RunDirectoryError(
            f"{str(folder)!r} is not a voltarm run folder (no {RESULTS} or {SUMMARY}); "
            "give a folder written by `voltarm run`"
        )
    if not (folder / RESULTS).is_file():
        raise RunDirectoryError(
            f"run folder {str(folder)!r} has no {RESULTS}: its results are missing"
        )
    result = SimResult.load(folder / RESULTS)
    summary: dict[str, Any] = {}
    if (folder / SUMMARY).is_file():
        summary = json.loads((folder / SUMMARY).read_text())
    return result, summary
