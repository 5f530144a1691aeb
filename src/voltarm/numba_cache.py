"""Where numba caches voltarm's compiled kernels, and what happens when it cannot.

voltarm's compiled code (the modules of :mod:`voltarm.kernels` and the controllers' laws in
:mod:`voltarm.control`) is cached in one folder per version of its sources
(:func:`voltarm.kernels.cache_dir`): ``<user cache>/voltarm/numba/<digest>``, or
``$NUMBA_CACHE_DIR/voltarm-<digest>`` when ``NUMBA_CACHE_DIR`` is set, so that a kernel compiled
from other sources is never loaded. :func:`install` makes numba's dispatchers of those modules
(and only those) use this folder through a cache of voltarm's:

- a cache file that cannot be read back (garbage, truncated, from another build) is set aside
  as ``<file>.damaged`` with a one-line warning, and the kernel compiled again;
- a cache folder that cannot be written (read-only, a file in the way, a full disk) means the
  kernels are compiled in memory for this process, with a one-line notice: numba never falls
  back to writing beside the sources (``voltarm/kernels/__pycache__``);
- a kernel compiled for types that are not voltarm's own (a controller defined in a script, a
  notebook or a test, whose kernel tuples another process cannot import) is compiled for this
  process only: written into the shared index, its types would make the index unreadable
  everywhere else;
- a cached kernel is read back without numba's refresh of its compiler (which imports the
  implementation of everything numba can compile, 0.2 s of a warm run); a compilation still
  refreshes it.

This relies on numba's caching classes (``numba.core.caching``), stable from numba 0.59 to 0.68.
"""

from __future__ import annotations

import contextlib
import inspect
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from numba.core import caching
from numba.core.dispatcher import Dispatcher

#: Messages said once per process (a warning or a notice on stderr).
_SAID: set[str] = set()
_STATE: dict[str, Any] = {"root": None, "usable": None, "why": ""}


def _say(kind: str, message: str) -> None:
    if kind not in _SAID:
        _SAID.add(kind)
        print(f"voltarm: {kind.split(':')[0]}: {message}", file=sys.stderr, flush=True)


def usable() -> bool:
    """Whether the cache folder can be written (checked once per process)."""
    if _STATE["usable"] is None:
        root = _STATE["root"]
        try:
            os.makedirs(root, exist_ok=True)
            tempfile.TemporaryFile(dir=root).close()
            _STATE["usable"] = True
        except OSError as exc:
            _STATE["usable"] = False
            _STATE["why"] = exc.strerror or type(exc).__name__
    return bool(_STATE["usable"])


def _in_memory(why: str) -> caching.NullCache:
    _say(
        "note:memory",
        f"the numba cache folder {_STATE['root']} cannot be written ({why}): compiling the "
        "kernels in memory for this run (set NUMBA_CACHE_DIR to a writable folder to keep them)",
    )
    return caching.NullCache()


class _KernelLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """A kernel's cache folder: a subfolder of the cache root per source folder."""

    def __init__(self, py_func: Callable[..., Any], py_file: str) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = os.path.join(_STATE["root"], self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self) -> str:
        return self._cache_path


_CompileResultCacheImpl: Any = caching.CompileResultCacheImpl


class _KernelCacheImpl(_CompileResultCacheImpl):
    """numba's cache of compile results, located by :class:`_KernelLocator` only (never in the
    source tree, whatever ``NUMBA_CACHE_LOCATOR_CLASSES`` says)."""

    def __init__(self, py_func: Callable[..., Any]) -> None:
        source = inspect.getfile(py_func)
        locator = _KernelLocator.from_function(py_func, source)
        if locator is None:
            raise OSError(f"cannot write the cache folder of {source}")
        self._lineno = py_func.__code__.co_firstlineno
        self._locator = locator
        qualname = getattr(py_func, "__qualname__", py_func.__name__)
        modname = os.path.splitext(os.path.basename(source))[0]
        self._filename_base = self.get_filename_base(
            f"{modname}.{qualname}", getattr(sys, "abiflags", "")
        )


class _KernelCache(caching.FunctionCache):
    """numba's function cache, which sets damaged files aside and gives up writing quietly."""

    _impl_class = _KernelCacheImpl

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        try:
            return self._load_compiled(sig, target_context)
        except Exception as exc:  # unpickling garbage raises assorted types
            self._set_aside()
            reason = ascii(str(exc).splitlines()[0][:100]) if str(exc) else "''"
            _say(
                "warning:damaged",
                f"damaged numba cache files in {self._cache_path} set aside as *.damaged "
                f"(first: {type(exc).__name__}: {reason}); compiling those kernels again",
            )
            return None

    def _load_compiled(self, sig: Any, target_context: Any) -> Any:
        """numba's ``load_overload`` without its refresh of the target context.

        That refresh imports and registers the implementation of everything numba can compile
        (about 0.2 s of CPU, a fifth of a warm run), which only a compilation needs (numba's
        compiler refreshes the context itself before it compiles). Machine code read back
        needs numba's runtime (the ``NRT_*`` symbols it calls), started here.
        """
        from numba.core.runtime import rtsys

        rtsys.initialize(target_context)
        with (
            self._guard_against_spurious_io_errors(),
            _locked(self._cache_file._index_path, shared=True),
        ):
            return self._load_overload(sig, target_context)

    def save_overload(self, sig: Any, data: Any) -> None:
        if not _importable_anywhere(sig):
            return
        try:
            with _locked(self._cache_file._index_path):
                super().save_overload(sig, data)
        except OSError as exc:
            self.disable()
            _in_memory(exc.strerror or type(exc).__name__)

    def _set_aside(self) -> int:
        """Rename this kernel's index and data files to ``*.damaged``; how many were."""
        index = Path(self._cache_file._index_path)
        moved = 0
        for path in [index, *index.parent.glob(index.stem + ".*.nbc")]:
            with contextlib.suppress(OSError):
                os.replace(path, path.with_name(path.name + ".damaged"))
                moved += 1
        return moved


@contextlib.contextmanager
def _locked(index_path: str, shared: bool = False) -> Any:
    """A lock on ``<index>.lock`` (POSIX; none elsewhere), exclusive to save a kernel, shared
    to load one: numba adds a kernel to its index by reading it, adding the entry, writing it
    back and then the data file, and two processes (a first run and its worker,
    :mod:`voltarm.compile_ahead`) that save kernels both call at once must not interleave
    those steps (two signatures would take the same data file), nor may a load read an index
    entry whose data file is not written yet."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    if shared and not os.path.isfile(index_path):  # nothing to read: no lock file made
        yield
        return
    try:
        os.makedirs(os.path.dirname(index_path), exist_ok=True)
        fh = open(index_path + ".lock", "a")  # noqa: SIM115  (closed below)
    except OSError:  # a folder that cannot take it: as numba alone
        yield
        return
    with fh:
        fcntl.flock(fh, fcntl.LOCK_SH if shared else fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _classes(numba_type: Any) -> Any:
    """The Python classes a numba type names (a named tuple's, and its members' in turn)."""
    cls = getattr(numba_type, "instance_class", None)
    if isinstance(cls, type):
        yield cls
    members = getattr(numba_type, "types", ())
    if isinstance(members, tuple):
        for member in members:
            yield from _classes(member)


def _importable_anywhere(sig: Any) -> bool:
    """Whether every class a signature's types name is a builtin or voltarm's own, so that any
    process can read the index the signature is written into."""
    args = getattr(sig, "args", sig)
    return all(
        cls.__module__ == "builtins" or cls.__module__.startswith("voltarm.")
        for arg in (args if isinstance(args, tuple) else (args,))
        for cls in _classes(arg)
    )


def _is_kernel(py_func: Callable[..., Any], folders: tuple[str, ...]) -> bool:
    try:
        source = os.path.realpath(inspect.getfile(py_func))
    except TypeError:
        return False
    return os.path.dirname(source) in folders


def install(root: str, *compiled_folders: str) -> None:
    """Make numba cache the functions defined in ``compiled_folders`` in ``root`` (see the
    module docstring). Idempotent; the root may change between calls (tests)."""
    if _STATE["root"] != root:
        _STATE.update(root=root, usable=None, why="")
    if getattr(Dispatcher.enable_caching, "_voltarm", False):
        return
    original = Dispatcher.enable_caching
    folders = tuple(os.path.realpath(folder) for folder in compiled_folders)

    def enable_caching(self: Any) -> None:
        if not _is_kernel(self.py_func, folders):
            original(self)
            return
        if not usable():
            self._cache = _in_memory(_STATE["why"])
            return
        try:
            self._cache = _KernelCache(self.py_func)
        except OSError as exc:
            self._cache = _in_memory(exc.strerror or str(exc))

    enable_caching._voltarm = True  # type: ignore[attr-defined]
    Dispatcher.enable_caching = enable_caching  # type: ignore[method-assign]


def cached(kernel: Any, types: tuple[Any, ...]) -> bool:
    """Whether ``kernel`` (a numba dispatcher) is compiled for the argument ``types`` in this
    process or in voltarm's cache, without loading it. A kernel that voltarm does not cache
    counts as cached (nothing else could compile it ahead), as does a plain function
    (``NUMBA_DISABLE_JIT``); a damaged index, as not cached (loading the kernel sets it aside
    with a warning, :class:`_KernelCache`)."""
    if not isinstance(kernel, Dispatcher) or tuple(types) in kernel.overloads:
        return True
    cache = getattr(kernel, "_cache", None)
    if not isinstance(cache, _KernelCache):
        return True
    try:
        context: Any = kernel.targetctx
        key = cache._index_key(tuple(types), context.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # a damaged index (its load sets it aside): not cached
        return False
