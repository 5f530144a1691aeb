"""Run folders: each run writes a new folder; what is done is written as it is done.

A run folder holds ``config.yaml`` (the resolved experiment, every default filled in),
``results.npz`` (every recorded signal), ``summary.json`` (metrics, status, and what became of
each optional product), ``robot/`` (the URDF and the motor table the run used, so that the folder
is a whole record), ``figures/`` and, where enabled, ``playback.html``.

The record (``config.yaml``, ``results.npz``, ``summary.json``, ``robot/``) is assembled in a
hidden temporary folder ``.<name>.<random>.partial`` next to its destination and renamed into
place as a whole, so an earlier run is never overwritten and an interrupted run never leaves a
half-written record under a run's name. The optional products (figures, playback) are written
into the run folder afterwards, each on its own: one that fails is recorded in ``summary.json``
(``"products": {"playback.html": "failed: ..."}``) and the run is kept. A run that fails is
written too, with ``"status": "failed"``, under a name ending in ``-failed``.

A partial folder has its owner marker (``.owner``, locked by the writing process) from its first
instant (:mod:`voltarm.partials`). One whose process is gone (killed while writing) is put in
place or removed by the next command in the same parent folder (:mod:`voltarm.recovery`): a run
killed mid-way keeps the rows it had streamed to disk as ``<name>_<date-time>-incomplete/``.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Callable, Mapping
from datetime import datetime
from pathlib import Path
from typing import Any

from voltarm import partials
from voltarm.errors import RunDirectoryError
from voltarm.run_folder import (  # the layout, named here too for the readers of run folders
    CONFIG,
    FIGURES,
    PLAYBACK,
    RESULTS,
    ROBOT,
    ROBOT_MOTORS,
    ROBOT_URDF,
    SUMMARY,
    copy_robot,
    write_summary,
)
from voltarm.run_record import RunRecord, check_parent
from voltarm.safe_yaml import load_json
from voltarm.sim import SimResult
from voltarm.validation import check_name

__all__ = [
    "CONFIG",
    "FIGURES",
    "PLAYBACK",
    "RESULTS",
    "ROBOT",
    "ROBOT_MOTORS",
    "ROBOT_URDF",
    "SUMMARY",
    "check_parent",
    "clean_stale_partials",
    "copy_robot",
    "load_run",
    "run_files",
    "write_folder",
    "write_products",
    "write_run",
    "write_summary",
]


def clean_stale_partials(parent: Path) -> list[Path]:
    """Put in place or remove the hidden ``.*.partial`` folders of ``parent`` whose writing
    process is gone (a run killed while writing, :mod:`voltarm.recovery`); return them."""
    from voltarm.recovery import recover_orphans

    return [orphan for orphan, _ in recover_orphans(parent)]


def write_folder(
    parent: str | Path, base: str, fill: Callable[[Path], None], stamp: bool = True
) -> Path:
    """Build a folder aside (hidden, in ``parent``, its owner marker in place from the start:
    :mod:`voltarm.partials`), let ``fill`` write into it, then move it into place as
    ``<base>_<YYYYmmdd-HHMMSS>[_N]`` (or ``<base>[_N]``) without ever replacing an existing
    folder. On any error the partial folder is removed.

    Raises:
        RunDirectoryError: If the folder cannot be written, or ``base`` is not a name.
    """
    check_name(base.removesuffix("-failed"), "folder name")
    parent = check_parent(parent)
    try:
        partial = partials.create(parent, base)
    except OSError as exc:
        raise RunDirectoryError(f"cannot create a folder in {str(parent)!r}: {exc}") from exc
    try:
        try:
            fill(partial.path)
        except OSError as exc:
            raise RunDirectoryError(
                f"cannot write in {str(parent)!r}: {exc.strerror or exc}"
            ) from exc
        name = f"{base}_{datetime.now().strftime('%Y%m%d-%H%M%S')}" if stamp else base
        try:
            return partials.place(partial, parent, name)
        except OSError as exc:
            raise RunDirectoryError(f"no free folder name for {name!r} in {str(parent)!r}") from exc
    except BaseException:
        partial.discard()
        raise


Product = Callable[[Path], Any]


def write_products(
    folder: Path, summary: dict[str, Any] | None, products: Mapping[str, Product]
) -> dict[str, str]:
    """Write each optional product (a file or folder named by its key) into a finished run
    folder, on its own: each is written aside and renamed into place, and ``summary.json``
    says what became of it as soon as it is done (``"written"``, or ``"failed: <reason>"``, a
    failed one removed, the others going on). Products not reached (interrupted, killed) stay
    ``"pending"`` as :class:`~voltarm.run_record.RunRecord` listed them; ``voltarm figures``
    and ``voltarm export`` write them later. ``summary`` None: a folder without one, left so.
    Returns ``{name: state}``."""
    products_before = (summary or {}).get("products")
    done: dict[str, str] = dict(products_before) if isinstance(products_before, dict) else {}
    for name, make in products.items():
        target = folder / name
        aside = folder / f".{name}.partial"
        try:
            _cleanup(aside)
            make(aside)
            _replace(aside, target)
            done[name] = "written"
        except KeyboardInterrupt:
            done[name] = "failed: interrupted"
            _cleanup(aside)
            if summary is not None:
                summary["products"] = done
                write_summary(folder, summary)
            raise
        except Exception as exc:  # an optional product must not lose the run
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            done[name] = f"failed: {type(exc).__name__}: {reason}"[:300]
            _cleanup(aside)
        if summary is not None:
            summary["products"] = done
            write_summary(folder, summary)
    return done


def _replace(aside: Path, target: Path) -> None:
    """Move a product written aside onto its name (a folder replaces the old one)."""
    if aside.is_dir() and target.is_dir():
        old = target.with_name(f".{target.name}.old")
        _cleanup(old)
        os.rename(target, old)
        os.rename(aside, target)
        _cleanup(old)
    else:
        os.replace(aside, target)


def _cleanup(target: Path) -> None:
    with contextlib.suppress(OSError):
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        else:
            target.unlink(missing_ok=True)
            Path(str(target) + ".partial").unlink(missing_ok=True)


def write_run(
    parent: str | Path,
    name: str,
    result: SimResult,
    config: dict[str, Any],
    summary: dict[str, Any],
    products: Mapping[str, Product] | None = None,
    failed: bool = False,
    robot: tuple[Path | None, Mapping[str, Any], tuple[Path, ...]] | None = None,
) -> Path:
    """Write a run folder under ``parent`` and return its path.

    The record (config, results, summary, robot) is moved into place first, as a whole; then
    the optional ``products`` are written one by one (see :func:`write_products`).

    Args:
        parent: Folder that holds the runs (created if needed).
        name: Experiment name; the folder is ``<name>_<YYYYmmdd-HHMMSS>[-failed][_N]``.
        result: The record.
        config: The resolved experiment, as a mapping.
        summary: Metrics and status (``products`` is added).
        products: ``{file or folder name: writer(path)}``, e.g. figures and playback.
        failed: Mark the folder name as a failed run.
        robot: ``(user URDF or None, motor table, package dirs)`` to copy into ``robot/``.

    Raises:
        RunDirectoryError: If the record cannot be written.
    """
    from voltarm.interrupts import held

    with held(), RunRecord(parent, name, config, robot, products=list(products or {})) as rec:
        folder = rec.finish(result, summary, failed)  # Ctrl-C or SIGTERM meanwhile acts after
    if products:
        write_products(folder, summary, products)
    return folder


def run_files(folder: Path) -> set[Path]:
    """The resolved paths of every file and folder of a run folder (a link that loops, which
    leads to no file, left out)."""
    out = set()
    for p in [folder, *folder.rglob("*")]:
        with contextlib.suppress(RuntimeError, OSError):
            out.add(p.resolve())
    return out


def load_run(folder: str | Path) -> tuple[SimResult, dict[str, Any]]:
    """The result and summary of a run folder.

    Raises:
        RunDirectoryError: If the folder is not a run, or its results are missing or unreadable.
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
        try:
            text = (folder / SUMMARY).read_bytes()
        except OSError as exc:
            raise RunDirectoryError(f"cannot read {str(folder / SUMMARY)!r}: {exc}") from exc
        loaded = load_json(text, repr(str(folder / SUMMARY)), RunDirectoryError)
        if not isinstance(loaded, dict):
            raise RunDirectoryError(f"{str(folder / SUMMARY)!r} is not a JSON object")
        summary = loaded
    return result, summary
