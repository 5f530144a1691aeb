"""Hidden partial folders and their owner marker, free of windows.

A folder is assembled as ``.<base>.<random>.partial`` next to where it will be, then renamed into
place. The protocol never leaves a moment in which a clean-up could take a live folder for an
orphan:

- **Creation**: the folder is made under a name the clean-up does not look at
  (``.<base>.<random>.new``), its ``.owner`` file is created and locked inside it, and only then
  is it renamed to ``.partial``: a ``.partial`` folder has its owner from its first instant.
- **Owner**: ``.owner`` holds ``pid start-time host`` and is kept locked (``flock``) by the
  writing process for the folder's whole life; the kernel drops the lock when that process ends,
  ``kill -9`` included.
- **Placing**: the folder is renamed to its final name *with* its owner inside, and the owner is
  removed from the final folder afterwards (the clean-up never looks at final names).
- **Clean-up** (:func:`claim`): a ``.partial`` folder is an orphan only if its ``.owner`` exists,
  its lock can be taken, and the process it names is not running (same host; a pid reused by
  another process is told apart by its start time). The one that takes the lock works on the
  orphan alone; another clean-up at the same moment skips it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: the pid test alone
    fcntl = None  # type: ignore[assignment]

OWNER = ".owner"
PARTIAL_SUFFIX = ".partial"
NEW_SUFFIX = ".new"
#: A ``.new`` folder (creation takes microseconds) older than this with a dead or no owner is
#: debris of a process killed while creating it.
NEW_DEBRIS_AGE_S = 600.0


def _start_time(pid: int) -> str:
    """The process's start time in clock ticks since boot (Linux), or '' where unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return ""
    fields = stat[stat.rfind(")") + 2 :].split()
    return fields[19] if len(fields) > 19 else ""


def _host() -> str:
    return socket.gethostname()


def owner_text(pid: int | None = None) -> str:
    """What ``.owner`` holds: ``pid start-time host``."""
    pid = os.getpid() if pid is None else pid
    return f"{pid} {_start_time(pid) or '-'} {_host()}\n"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    return True


def owner_alive(text: str) -> bool:
    """Whether the process an ``.owner`` names may still be running (True when it cannot be
    told: another host, an unreadable marker)."""
    parts = text.split()
    try:
        pid = int(parts[0])
    except (IndexError, ValueError):
        return True  # not ours to judge
    if pid <= 0:
        return True
    if len(parts) >= 3 and parts[2] != _host():
        return True  # another machine's process (a shared folder): never ours to remove
    if not _pid_alive(pid):
        return False
    if len(parts) >= 2 and parts[1] != "-":
        now = _start_time(pid)
        return not now or now == parts[1]  # the pid reused by a later process: the owner is gone
    return True


@dataclass
class Partial:
    """A partial folder this process owns: its path and the locked owner file."""

    path: Path
    fd: int = field(repr=False)

    def close(self) -> None:
        """Drop the owner's lock (the folder is placed or gone)."""
        if self.fd >= 0:
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = -1

    def discard(self) -> None:
        """Remove the folder and drop the lock."""
        shutil.rmtree(self.path, ignore_errors=True)
        self.close()


def _lock(fd: int, blocking: bool) -> bool:
    if fcntl is None:  # pragma: no cover
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
    except BlockingIOError:
        return False
    except OSError:  # a file system without locks: the pid test decides
        return True
    return True


def create(parent: Path, base: str) -> Partial:
    """A new ``.<base>.<random>.partial`` folder in ``parent``, its owner marker locked inside
    from the moment it has that name.

    Raises:
        OSError: If the folder cannot be made.
    """
    umask = os.umask(0)
    os.umask(umask)
    for _ in range(100):
        tmp = Path(tempfile.mkdtemp(prefix=f".{base}.", suffix=NEW_SUFFIX, dir=parent))
        fd = -1
        try:
            fd = os.open(tmp / OWNER, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            _lock(fd, blocking=True)
            os.write(fd, owner_text().encode())
            tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; a run folder is an ordinary one
            final = tmp.with_name(tmp.name.removesuffix(NEW_SUFFIX) + PARTIAL_SUFFIX)
            if final.exists():  # a rename would replace an empty folder of that name
                raise FileExistsError(str(final))
            os.rename(tmp, final)
        except BaseException as exc:
            if fd >= 0:
                os.close(fd)
            shutil.rmtree(tmp, ignore_errors=True)
            if isinstance(exc, FileExistsError):
                continue
            raise
        return Partial(final, fd)
    raise FileExistsError(f"no free partial folder name for {base!r} in {str(parent)!r}")


def place(partial: Partial, parent: Path, name: str) -> Path:
    """Rename the partial folder to ``name`` (or ``name_1``, ``name_2``, ...: never onto an
    existing folder), then remove its owner marker; return the final path.

    Raises:
        FileExistsError: If no free name is found.
    """
    for i in range(1000):
        final = parent / (name if i == 0 else f"{name}_{i}")
        if final.exists():
            continue
        try:
            os.rename(partial.path, final)  # fails if another run took the name meanwhile
        except OSError:
            if not partial.path.exists():
                raise
            continue
        partial.path = final
        with contextlib.suppress(OSError):
            (final / OWNER).unlink()
        partial.close()
        return final
    raise FileExistsError(f"no free folder name for {name!r} in {str(parent)!r}")


def claim(path: Path) -> Partial | None:
    """Take an orphan partial folder: its ``.owner`` exists, its lock is free and its process
    is gone. Returns the claimed folder (locked: no other clean-up takes it), or None when the
    folder is live, being renamed, has no owner marker, or is not there any more."""
    owner = path / OWNER
    try:
        fd = os.open(owner, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None  # no owner marker (yet, or any more): never an orphan
    try:
        if not _lock(fd, blocking=False):
            raise _LiveError
        # the folder may have been renamed (placed, or claimed by another clean-up) meanwhile
        if not os.path.samestat(os.fstat(fd), os.stat(owner)):
            raise _LiveError
        if owner_alive(os.pread(fd, 4096, 0).decode(errors="replace")):
            raise _LiveError
    except (_LiveError, OSError):
        os.close(fd)
        return None
    return Partial(path, fd)


class _LiveError(Exception):
    """The folder is not an orphan."""


def new_debris(parent: Path) -> list[Path]:
    """``.new`` folders left by a process killed in the microseconds of a creation: no live
    owner and older than :data:`NEW_DEBRIS_AGE_S`."""
    out = []
    for path in parent.glob(f".*{NEW_SUFFIX}"):
        try:
            age = time.time() - path.stat().st_mtime
        except OSError:
            continue
        if not path.is_dir() or age < NEW_DEBRIS_AGE_S:
            continue
        got = claim(path)
        if got is not None:
            got.close()
            out.append(path)
        elif not (path / OWNER).exists():
            out.append(path)
    return out
