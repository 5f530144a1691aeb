"""Compiled kernels of the hot paths (numba), and the cache of all of voltarm's compiled code
(these modules and the controllers' laws in :mod:`voltarm.control`).

Numba caches the compiled kernels on disk (``cache=True``). By default it writes the cache into
``__pycache__`` beside the sources, which fails in a read-only install and mixes build products
into the source tree; voltarm caches its kernels in a folder per version of their sources
instead (:func:`cache_dir`): ``platformdirs.user_cache_dir("voltarm")/numba/<digest>``, or
``$NUMBA_CACHE_DIR/voltarm-<digest>`` when ``NUMBA_CACHE_DIR`` is set. A damaged cache file is
set aside, and a cache folder that cannot be written means compiling in memory
(:mod:`voltarm.numba_cache`). This module is imported before any kernel module is decorated,
and Dask worker processes import it too, so they share the same cache.
"""

from __future__ import annotations

import os


def compiled_folders() -> tuple[str, ...]:
    """The folders whose modules hold voltarm's compiled code: ``voltarm/kernels`` and
    ``voltarm/control`` (each controller's law lives in its module)."""
    folder = os.path.dirname(os.path.abspath(__file__))
    return folder, os.path.join(os.path.dirname(folder), "control")


def _sources_digest() -> str:
    """A hash of the source files of voltarm's compiled code (:func:`compiled_folders`).

    Numba invalidates a cached kernel when its own file changes, not when a kernel it calls
    (in another file) does: ``closed_loop`` in ``loop.py`` would keep the code of an edited
    ``rigid_body.py`` or of a controller's law. A cache folder per version of those sources
    avoids that; the status codes the kernels compile in (``voltarm/status.py``) count as a
    source too.
    """
    import hashlib

    digest = hashlib.sha256()
    files = [
        os.path.join(folder, name)
        for folder in compiled_folders()
        for name in sorted(os.listdir(folder))
        if name.endswith(".py")
    ]
    package = os.path.dirname(compiled_folders()[0])
    files.append(os.path.join(package, "status.py"))
    for path in files:
        with open(path, "rb") as fh:
            digest.update(os.path.relpath(path, package).encode() + b"\0" + fh.read())
    return digest.hexdigest()[:16]


def default_cache_dir() -> str:
    """The numba cache folder voltarm uses when ``NUMBA_CACHE_DIR`` is not set: one per
    version of the kernels' sources, under the user cache folder."""
    from platformdirs import user_cache_dir

    return os.path.join(user_cache_dir("voltarm", appauthor=False), "numba", _sources_digest())


def cache_dir() -> str:
    """The folder voltarm's kernels are cached in: ``$NUMBA_CACHE_DIR/voltarm-<digest>`` when
    ``NUMBA_CACHE_DIR`` is set, else :func:`default_cache_dir` (``<digest>``: a hash of the
    kernels' sources)."""
    base = os.environ.get("NUMBA_CACHE_DIR")
    if base:
        return os.path.join(base, f"voltarm-{_sources_digest()}")
    return default_cache_dir()


def _install() -> None:
    from voltarm.numba_cache import install

    install(cache_dir(), *compiled_folders())


_install()
