"""The cache of URDF validations: a URDF whose bytes yourdfpy validated before skips yourdfpy.

yourdfpy imports trimesh (half a second), so that a run of an unchanged URDF does not, the
verdict of its validation is kept in the user cache folder (``~/.cache/voltarm/urdf/`` on
Linux, or ``VOLTARM_URDF_CACHE``), one JSON file per URDF content. An entry is trusted only
when it verifies: its own ``digest`` (SHA-256 of the rest of the entry) matches, it was written
by this :data:`VALIDATION_VERSION` of voltarm's checks with this version of yourdfpy, for a URDF
of exactly these bytes and with exactly the description voltarm reads from them now. Anything
else (a damaged, foreign, older or planted entry, a symbolic link, a file too large, a folder,
a FIFO) is ignored, the URDF validated again and the entry rewritten.

The entry replaces only yourdfpy's structural validation: the physical checks (masses,
inertias, ``<mimic>`` joints) are made on every load from the XML, cached or not.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import stat
import tempfile
from pathlib import Path
from typing import Any

from voltarm.robot.urdf_description import URDFDescription

#: The version of voltarm's URDF checks; an entry written by another is not trusted.
VALIDATION_VERSION = 2
#: An entry larger than this is not read [bytes].
MAX_ENTRY_BYTES = 4_000_000


def folder() -> Path | None:
    """The cache folder (None where platformdirs is missing)."""
    try:
        from platformdirs import user_cache_dir
    except ImportError:  # pragma: no cover - a dependency
        return None
    return Path(
        os.environ.get("VOLTARM_URDF_CACHE")
        or os.path.join(user_cache_dir("voltarm", appauthor=False), "urdf")
    )


def _validator() -> str:
    import importlib.metadata

    try:
        return f"yourdfpy {importlib.metadata.version('yourdfpy')}"
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - a dependency
        return "yourdfpy ?"


def _digest(body: dict[str, Any]) -> str:
    canonical = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(canonical.encode("ascii")).hexdigest()


def entry(data: bytes, desc: URDFDescription) -> dict[str, Any]:
    """The entry that records a passed validation of a URDF with these bytes."""
    body = {
        "validation": VALIDATION_VERSION,
        "validator": _validator(),
        "urdf_sha256": hashlib.sha256(data).hexdigest(),
        "description": json.loads(json.dumps(desc.as_dict())),
    }
    return {**body, "digest": _digest(body)}


def path_of(data: bytes) -> Path | None:
    """Where the entry of a URDF with these bytes is kept (None: nowhere)."""
    base = folder()
    return None if base is None else base / (hashlib.sha256(data).hexdigest()[:32] + ".json")


def _read(path: Path) -> bytes | None:
    """The bytes of a regular file of at most :data:`MAX_ENTRY_BYTES` at ``path`` itself (not
    through a link), else None."""
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        return None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_ENTRY_BYTES:
            return None
        with os.fdopen(fd, "rb", closefd=False) as fh:
            return fh.read(MAX_ENTRY_BYTES + 1)
    except OSError:
        return None
    finally:
        os.close(fd)


def verified(data: bytes, desc: URDFDescription) -> bool:
    """Whether the cache holds a verified entry for a URDF with these bytes and description."""
    path = path_of(data)
    raw = _read(path) if path is not None else None
    if raw is None:
        return False
    try:
        found = json.loads(raw.decode("utf-8"))
    except (ValueError, RecursionError):  # damaged, not UTF-8, or nested to exhaust the stack
        return False
    expected = entry(data, desc)
    return (
        isinstance(found, dict)
        and found.get("digest") == _digest({k: v for k, v in found.items() if k != "digest"})
        and found == expected
    )


def store(data: bytes, desc: URDFDescription) -> None:
    """Record a passed validation (atomically; replacing whatever was there, a link included).
    A cache folder that cannot be written is left alone: the URDF is validated every time."""
    path = path_of(data)
    if path is None:
        return
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(json.dumps(entry(data, desc)))
            os.replace(tmp, path)
        except OSError:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
