"""The folder of a sweep or a tuning: created fresh, or resumed only if it is one of its kind.

A study writes into ``<out>/<name>`` over many sessions (a sweep's points, a tuning's
journal), so unlike a run folder it cannot be assembled aside and renamed into place. What may
be found there instead is refused with one line (:class:`voltarm.errors.RunDirectoryError`):

- a symbolic link (planted, or shared in an archive): a study is never written through a link,
  and nothing inside a study folder may be a link either;
- a file, or a run folder of ``voltarm run`` (a study named like a run would add its files to
  the run's record);
- a folder that is not recognisably a study of the same kind: it has files but not the kind's
  marker (a sweep's ``sweep.json``, a tuning's ``study.journal``).

A folder that does not exist is created with :func:`os.mkdir`, which does not follow a link in
its place; an empty folder counts as new.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from voltarm.errors import RunDirectoryError

#: Files of which one marks a run folder of ``voltarm run``.
RUN_FILES = ("results.npz", "summary.json", "config.yaml")


def open_study_folder(parent: Path, name: str, kind: str, marker: str) -> Path:
    """``parent / name`` for a study of ``kind`` (``"sweep"``, ``"tune"``): a new folder, or
    an existing one to resume that holds ``marker`` and no symbolic link.

    Args:
        parent: The ``--out`` folder (exists).
        name: The study's name (already checked to be a plain name).
        kind: What the study is, for the messages.
        marker: The file that marks a folder of this kind.

    Raises:
        RunDirectoryError: If the folder is a link, a file, a run folder, another kind of
            folder, or holds a link.
    """
    folder = parent / name
    where = f"{kind} folder {str(folder)!r}"
    try:
        os.mkdir(folder)
        return folder
    except FileExistsError:
        pass
    except OSError as exc:
        raise RunDirectoryError(f"{where}: cannot be created: {exc.strerror or exc}") from exc
    mode = os.lstat(folder).st_mode
    if stat.S_ISLNK(mode):
        raise RunDirectoryError(
            f"{where} is a symbolic link: a study is never written through a link; remove it "
            "or give another name or --out"
        )
    if not stat.S_ISDIR(mode):
        raise RunDirectoryError(f"{where} is a file: give another name or --out")
    entries = {entry.name for entry in os.scandir(folder)}
    run = [f for f in RUN_FILES if f in entries]
    if run:
        raise RunDirectoryError(
            f"{where} is a run folder of `voltarm run` (it holds {run[0]}): a {kind} named like "
            "a run would write into its record; give another name or --out"
        )
    if entries and marker not in entries:
        raise RunDirectoryError(
            f"{where} exists and is not a {kind} folder (it has no {marker}): give another name "
            "or --out, or remove the folder"
        )
    _refuse_links(folder, where)
    return folder


def _refuse_links(folder: Path, where: str) -> None:
    """Refuse a study folder that holds a symbolic link (or a marker that is not a file)."""
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            if path.is_symlink():
                raise RunDirectoryError(
                    f"{where} holds a symbolic link, {str(path.relative_to(folder))!r}: a study "
                    "is never written through a link; remove it to resume"
                )
