"""Resolving the paths of files voltarm is given, with a symbolic link that loops refused.

``Path.resolve()`` raises ``RuntimeError("Symlink loop from ...")`` on Python 3.11 (``OSError``
on later versions) when a link leads back to itself, which reached the user as a traceback
(a run folder whose ``robot/robot.urdf`` loops, ``export --html`` onto such a link, a config's
``robot.urdf`` or ``motors`` naming one). :func:`resolved` says so in one line.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from voltarm.errors import ConfigError, VoltarmError


def resolved(
    path: str | Path, what: str, error: Callable[[str], VoltarmError] = ConfigError
) -> Path:
    """``Path(path).resolve()``.

    Raises:
        VoltarmError: ``error(message)`` if the path is a symbolic link that loops, or cannot
            be resolved at all.
    """
    try:
        return Path(path).resolve()
    except RuntimeError:  # Python 3.11: a loop
        problem = "is a symbolic link that loops (it leads back to itself)"
    except OSError as exc:  # later Pythons: ELOOP; or a name too long, ...
        problem = f"cannot be resolved: {exc.strerror or exc}"
    raise error(f"{what} {str(path)!r} {problem}: give the file itself")


def resolved_or_none(path: str | Path) -> Path | None:
    """``Path(path).resolve()``, or None for a link that loops (it names no file)."""
    try:
        return Path(path).resolve()
    except (RuntimeError, OSError):
        return None
