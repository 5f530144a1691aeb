"""A run folder in the making.

:class:`RunRecord` creates the run's hidden partial folder before the simulation (its owner
marker in place from the first instant, :mod:`voltarm.partials`), writes ``config.yaml`` and
``robot/`` into it at once, streams the record into it while the run goes
(:mod:`voltarm.sim.stream`), and :meth:`RunRecord.finish` writes ``results.npz`` and
``summary.json`` (the optional products listed as ``"pending"``), removes the stream and renames
the folder into place. Left by an exception, it keeps the streamed rows as an ``-incomplete``
folder, or removes the partial folder when there are none; left by ``kill -9``, the next command
in the same parent folder does that (:mod:`voltarm.recovery`).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml

from voltarm import partials
from voltarm.errors import RunDirectoryError
from voltarm.recovery import recover, recover_orphans
from voltarm.run_folder import CONFIG, PENDING, RESULTS, copy_robot, stamp, write_summary
from voltarm.sim import SimResult
from voltarm.sim.stream import STREAM, SegmentStream
from voltarm.validation import check_name

RobotFiles = tuple[Path | None, Mapping[str, Any], tuple[Path, ...]]


def check_parent(parent: str | Path, what: str = "--out", create: bool = True) -> Path:
    """Make sure runs can be written in ``parent`` (created if needed), before any work.

    Args:
        parent: The folder that holds the runs.
        what: How the messages name it.
        create: False: a folder that does not exist yet is not made, only checked to be
            creatable (its nearest existing parent a writable folder), so that a run refused
            afterwards leaves no empty folder behind.

    Raises:
        RunDirectoryError: If it is a file, or cannot be created or written.
    """
    parent = Path(parent)
    if parent.exists() and not parent.is_dir():
        raise RunDirectoryError(
            f"{what} {str(parent)!r} is a file, not a folder: give a folder to hold the runs"
        )
    if not create and not parent.exists():
        ancestor = next(p for p in parent.absolute().parents if p.exists())
        problem = "a file" if not ancestor.is_dir() else "not writable"
        if problem == "a file" or not os.access(ancestor, os.W_OK | os.X_OK):
            raise RunDirectoryError(
                f"{what} {str(parent)!r}: cannot create the folder: {str(ancestor)!r} is {problem}"
            )
        return parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunDirectoryError(
            f"{what} {str(parent)!r}: cannot create the folder: {exc.strerror or exc}"
        ) from exc
    if not os.access(parent, os.W_OK | os.X_OK):
        raise RunDirectoryError(f"{what} {str(parent)!r}: the folder is not writable")
    kept = [str(k) for _orphan, k in recover_orphans(parent) if k is not None]
    if len(kept) == 1:
        print(f"voltarm: note: the record of a run that was killed is kept in {kept[0]}",
              file=sys.stderr)  # fmt: skip
    elif kept:  # one line for them all
        print(f"voltarm: note: the records of {len(kept)} runs that were killed are kept in "
              f"{', '.join(kept[:3])}" + (f" and {len(kept) - 3} more" if len(kept) > 3 else ""),
              file=sys.stderr)  # fmt: skip
    return parent


class RunRecord:
    """The partial folder of one run, from before its first tick until it is in place.

    Args:
        parent: Folder that holds the runs (checked, created if needed).
        name: Experiment name.
        config: The resolved experiment (``config.yaml``).
        robot: ``(user URDF or None, motor table, package dirs)`` for ``robot/``.
        extras: Entries of ``summary.json`` known before the run (experiment, check, ...).
        products: Names of the optional products the run will write.

    Raises:
        RunDirectoryError: If the folder cannot be created or written.
    """

    def __init__(
        self,
        parent: str | Path,
        name: str,
        config: Mapping[str, Any],
        robot: RobotFiles | None = None,
        extras: Mapping[str, Any] | None = None,
        products: Sequence[str] = (),
    ) -> None:
        self.name = check_name(name, "run name")
        self.parent = check_parent(parent)
        self.started = stamp()
        self.extras = dict(extras or {})
        self.products = list(products)
        self.stream_writer: SegmentStream | None = None
        self.folder: Path | None = None
        try:
            self.partial = partials.create(self.parent, self.name)
        except OSError as exc:
            raise RunDirectoryError(
                f"cannot create a folder in {str(self.parent)!r}: {exc.strerror or exc}"
            ) from exc
        try:
            (self.path / CONFIG).write_text(yaml.safe_dump(dict(config), sort_keys=False))
            if robot is not None:
                copy_robot(self.path, *robot)
        except OSError as exc:
            self.partial.discard()
            raise RunDirectoryError(
                f"cannot write in {str(self.parent)!r}: {exc.strerror or exc}"
            ) from exc
        except BaseException:
            self.partial.discard()
            raise

    @property
    def path(self) -> Path:
        """The partial folder (the final folder once placed)."""
        return self.partial.path

    def info(self) -> dict[str, Any]:
        """What a recovery of this folder needs besides the rows."""
        return {"name": self.name, "stamp": self.started, "summary": self.extras,
                "products": self.products}  # fmt: skip

    def stream(self, on_last: Callable[[], None] | None = None) -> SegmentStream:
        """The ``on_segment`` callback that streams the record into the partial folder."""
        self.stream_writer = SegmentStream(self.path, self.info(), on_last=on_last)
        return self.stream_writer

    def finish(self, result: SimResult, summary: dict[str, Any], failed: bool = False) -> Path:
        """Write ``results.npz`` and ``summary.json`` (``products``: each ``"pending"``), and
        move the folder into place as ``<name>_<date-time>[-failed][_N]``; return it.

        Raises:
            RunDirectoryError: If the record cannot be written.
        """
        import shutil

        if self.products:
            summary["products"] = {name: PENDING for name in self.products}
        try:
            result.save(self.path / RESULTS)
            write_summary(self.path, summary)
            shutil.rmtree(self.path / STREAM, ignore_errors=True)
            name = f"{self.name}_{stamp()}" + ("-failed" if failed else "")
            self.folder = partials.place(self.partial, self.parent, name)
        except OSError as exc:
            raise RunDirectoryError(
                f"cannot write in {str(self.parent)!r}: {exc.strerror or exc}"
            ) from exc
        return self.folder

    def abandon(self) -> Path | None:
        """The run ended without :meth:`finish`: keep the streamed rows as an ``-incomplete``
        folder (returned), or remove the partial folder."""
        if self.folder is not None:
            return self.folder
        return recover(self.partial, self.parent)

    def __enter__(self) -> RunRecord:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self.folder is None:
            self.abandon()
