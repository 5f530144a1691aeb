"""numba's cache of voltarm's kernels (issue 18, item 4): one folder per version of the kernels'
sources with ``NUMBA_CACHE_DIR`` too, damaged files set aside with one warning, and an
unwritable cache folder meaning compiling in memory, never writing beside the sources.

Every test compiles a real kernel with real numba in a child process (a small one,
``amplifier_into``, so that it takes a second or two), but one that asks this process: and
:func:`voltarm.numba_cache.cached` says whether a kernel is compiled, in a process or in the
cache, without loading it (what a first run's worker is not given, :mod:`voltarm.compile_ahead`;
issue 19).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba import njit, typeof

import voltarm.compile_ahead as ahead
from conftest import ROOT
from voltarm.kernels.amplifier import amplifier_into
from voltarm.numba_cache import cached

SRC = ROOT / "src"
COMPILE = (
    "import numpy as np\n"
    "from voltarm.kernels import cache_dir\n"
    "from voltarm.kernels.amplifier import amplifier_into\n"
    "out = np.zeros(2)\n"
    "assert amplifier_into(np.array([1.0, 9.0]), np.array([5.0, 5.0]), out)\n"
    "assert list(out) == [1.0, 5.0]\n"
    "print(cache_dir())\n"
)


def _env(extra: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")])
    return env | extra


def _compile(
    env_extra: dict[str, str], prefix: tuple[str, ...] = ()
) -> subprocess.CompletedProcess[str]:
    res = subprocess.run([*prefix, sys.executable, "-c", COMPILE], capture_output=True,
                         text=True, env=_env(env_extra), timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    return res


def _numba_files(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc")}


def test_the_source_version_subfolder_applies_to_numba_cache_dir(tmp_path: Path) -> None:
    from voltarm.kernels import _sources_digest

    res = _compile({"NUMBA_CACHE_DIR": str(tmp_path)})
    used = Path(res.stdout.strip())
    assert used == tmp_path / f"voltarm-{_sources_digest()}"
    assert any("amplifier_into" in p.name for p in _numba_files(used))
    assert _numba_files(tmp_path) == _numba_files(used)  # nothing of ours outside it
    # a stale kernel of other sources, left directly in NUMBA_CACHE_DIR, is never looked at
    assert res.stderr == ""


@pytest.mark.slow
def test_damaged_cache_files_are_set_aside_with_one_warning(tmp_path: Path) -> None:
    env = {"NUMBA_CACHE_DIR": str(tmp_path)}
    used = Path(_compile(env).stdout.strip())
    files = [p for p in _numba_files(used) if "amplifier_into" in p.name]
    assert {p.suffix for p in files} == {".nbi", ".nbc"}
    for path in files:  # garbage where the cache was, and a stray file beside
        path.write_bytes(os.urandom(64))
    (files[0].parent / "stray.bin").write_bytes(os.urandom(64))
    res = _compile(env)
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "voltarm: warning: damaged numba cache files in "
    ), res.stderr
    assert "set aside as *.damaged" in lines[0] and "compiling those kernels again" in lines[0]
    for path in files:
        assert path.with_name(path.name + ".damaged").is_file()
    res = _compile(env)  # compiled again and cached afresh: quiet from now on
    assert res.stderr == ""


@pytest.mark.slow
def test_a_cache_folder_in_a_file_means_compiling_in_memory(tmp_path: Path) -> None:
    before = _numba_files(SRC)
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder would be")
    res = _compile({"NUMBA_CACHE_DIR": str(blocker)})
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("voltarm: note: the numba cache folder ")
    assert "cannot be written" in lines[0] and "compiling the kernels in memory" in lines[0]
    assert _numba_files(SRC) == before  # numba did not fall back to kernels/__pycache__


def _read_only(folder: Path) -> tuple[str, ...]:
    """A command prefix under which ``folder`` is read-only: for root (whom file modes do not
    bind), a read-only bind mount in a private mount namespace that ends with the child;
    otherwise none (the folder's mode is enough)."""
    if os.geteuid() != 0:
        folder.chmod(0o555)
        return ()
    prefix = ("unshare", "--mount", "--propagation", "private", "sh", "-c",
              'mount --bind -o ro "$0" "$0" && exec "$@"', str(folder))  # fmt: skip
    probe = subprocess.run([*prefix, "true"], capture_output=True, text=True, check=False)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a read-only folder as root here: {probe.stderr.strip()}")
    return prefix


@pytest.mark.slow
def test_a_read_only_cache_folder_means_compiling_in_memory(tmp_path: Path) -> None:
    before = _numba_files(SRC)
    cache = tmp_path / "cache"
    cache.mkdir()
    try:
        res = _compile({"NUMBA_CACHE_DIR": str(cache)}, _read_only(cache))
    finally:
        cache.chmod(0o755)
    lines = res.stderr.splitlines()
    assert len(lines) == 1, res.stderr
    assert "cannot be written (Read-only file system)" in lines[0] or (
        "cannot be written (Permission denied)" in lines[0]
    )
    assert "compiling the kernels in memory" in lines[0]
    assert not _numba_files(cache)
    assert _numba_files(SRC) == before  # numba did not fall back to kernels/__pycache__


LOAD_THEN_COMPILE = (
    "import sys\n"
    "import numpy as np\n"
    "from voltarm.kernels.amplifier import amplifier_into, amplify\n"
    "out = np.zeros(2)\n"
    "assert amplifier_into(np.array([1.0, 9.0]), np.array([5.0, 5.0]), out)\n"
    "assert list(out) == [1.0, 5.0]\n"
    "print(amplifier_into.stats.cache_hits.total(), 'numba.np.linalg' in sys.modules)\n"
    "assert list(amplify(np.array([-7.0, 2.0]), np.array([5.0, 5.0]))) == [-5.0, 2.0]\n"
    "print(amplify.stats.cache_misses.total(), 'numba.np.linalg' in sys.modules)\n"
)


@pytest.mark.slow
def test_a_cached_kernel_loads_without_numbas_compiler_registries(tmp_path: Path) -> None:
    # numba's own load refreshes its target context first, importing the implementation of
    # everything it can compile (numba.np.linalg and the rest, 0.2 s); loading machine code
    # needs none of it, and a compilation later in the same process still refreshes it
    env = {"NUMBA_CACHE_DIR": str(tmp_path)}
    _compile(env)
    res = subprocess.run([sys.executable, "-c", LOAD_THEN_COMPILE], capture_output=True,
                         text=True, env=_env(env), timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    loaded, compiled = res.stdout.splitlines()
    assert loaded == "1 False"  # read from the cache, registries not imported
    assert compiled == "1 True"  # compiled (not cached yet): numba refreshed them itself
    assert res.stderr == ""


def _python(code: str, env: dict[str, str]) -> list[str]:
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    return res.stdout.splitlines()


def _index_files(cache: Path, stem: str) -> list[Path]:
    """The numba index files of kernel ``stem`` (``<module>.<qualname>``) in a cache root."""
    return sorted(cache.rglob(f"{stem}-*.nbi"))


# --- numba_cache.cached ---------------------------------------------------------------------

#: In a child: ``cached`` for float64 and float32 arrays, before and after calling the kernel
#: with float64 arrays, and whether numba compiled it (or loaded it: ``cache_hits``).
CACHED = (
    "import sys\n"
    "import numpy as np\n"
    "from numba import typeof\n"
    "from voltarm.kernels.amplifier import amplifier_into\n"
    "from voltarm.numba_cache import cached\n"
    "f64 = (typeof(np.zeros(2)),) * 3\n"
    "f32 = (typeof(np.zeros(2, dtype=np.float32)),) * 3\n"
    "print('before', cached(amplifier_into, f64), cached(amplifier_into, f32),\n"
    "      len(amplifier_into.overloads))\n"
    "out = np.zeros(2)\n"
    "assert amplifier_into(np.array([1.0, 9.0]), np.array([5.0, 5.0]), out)\n"
    "assert list(out) == [1.0, 5.0]\n"
    "stats = amplifier_into.stats\n"
    "print('after', cached(amplifier_into, f64), cached(amplifier_into, f32),\n"
    "      stats.cache_hits.total(), stats.cache_misses.total())\n"
)


@pytest.fixture(scope="module")
def amplifier_cache(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    """A numba cache that a child filled with ``amplifier_into`` for float64 arrays: the
    folder and what the child said (:data:`CACHED`)."""
    folder = tmp_path_factory.mktemp("amplifier")
    return folder, _python(CACHED, _env({"NUMBA_CACHE_DIR": str(folder)}))


def test_cached_says_what_this_process_compiled_and_nothing_else() -> None:
    """Compiled (or loaded) here for float64 arrays: cached for them, so no worker for it
    (:mod:`voltarm.compile_ahead`); a function voltarm does not cache counts as cached
    (nothing could compile it ahead)."""
    out = np.zeros(2)
    assert amplifier_into(np.array([1.0, 9.0]), np.array([5.0, 5.0]), out)
    f64 = (typeof(np.zeros(2)),) * 3
    assert f64 in amplifier_into.overloads and cached(amplifier_into, f64)
    assert not ahead.needs_compiling(amplifier_into, (out, out, out))

    @njit
    def not_ours(x: float) -> float:  # pragma: no cover - compiled
        return 2.0 * x

    assert cached(not_ours, (typeof(1.0),)) and not not_ours.overloads


def test_cached_sees_another_process_kernel_in_the_cache_without_loading_it(
    amplifier_cache: tuple[Path, list[str]],
) -> None:
    """A fresh cache: not cached until compiled; another process then sees it cached before
    it loads anything, and its call loads it from the cache instead of compiling it."""
    folder, first = amplifier_cache
    assert first == ["before False False 0", "after True False 0 1"]  # compiled there
    assert _index_files(folder, "amplifier.amplifier_into")
    second = _python(CACHED, _env({"NUMBA_CACHE_DIR": str(folder)}))
    assert second == ["before True False 0", "after True False 1 0"]  # loaded, not compiled


def test_cached_takes_a_damaged_index_for_not_cached(
    amplifier_cache: tuple[Path, list[str]], tmp_path: Path
) -> None:
    """The cache's own promise (:mod:`voltarm.numba_cache`): a damaged file is never fatal."""
    folder = tmp_path / "numba"
    shutil.copytree(amplifier_cache[0], folder)
    (index,) = _index_files(folder, "amplifier.amplifier_into")
    index.write_bytes(b"\x09 not a pickle" + os.urandom(32))
    code = CACHED.split("out = np.zeros(2)")[0]  # the question only
    assert _python(code, _env({"NUMBA_CACHE_DIR": str(folder)})) == ["before False False 0"]
