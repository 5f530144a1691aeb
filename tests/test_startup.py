"""Start-up: numba's cache outside the source tree, imports only what a command needs, the
compile message of a first run, ``voltarm warmup``. (Timings are in bench/bench_startup.py.)"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from conftest import CONFIGS, ROOT
from voltarm import cli

if TYPE_CHECKING:  # for annotations only (a test imports what it patches itself)
    from voltarm.config import LoadedConfig
    from voltarm.experiment import Experiment

SRC = ROOT / "src"


def _python(code: str, env: dict[str, str]) -> str:
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    return res.stdout


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")])
    env.update(extra)
    return env


def _cache_files(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc")}


def test_numba_cache_goes_to_the_user_cache_folder_not_the_source_tree(tmp_path: Path) -> None:
    before = _cache_files(SRC)
    code = (
        "import numpy as np\n"
        "from voltarm.kernels import cache_dir\n"
        "from voltarm.kernels.amplifier import amplifier_into\n"
        "out = np.zeros(2)\n"
        "assert amplifier_into(np.array([1.0, 9.0]), np.array([5.0, 5.0]), out)\n"
        "assert list(out) == [1.0, 5.0]\n"
        "print(cache_dir())\n"
    )
    # XDG_CACHE_HOME is where platformdirs puts user caches on Linux
    out = _python(code, _env(XDG_CACHE_HOME=str(tmp_path / "xdg"))).strip()
    if sys.platform.startswith("linux"):
        assert Path(out).parent == tmp_path / "xdg" / "voltarm" / "numba"
    # one folder per version of the kernels' sources: numba does not see an edit of a kernel
    # that a cached kernel of another file calls
    from voltarm.kernels import _sources_digest

    assert Path(out).name == _sources_digest() and len(_sources_digest()) == 16
    written = _cache_files(Path(out))
    assert any("amplifier_into" in p.name for p in written)
    assert _cache_files(SRC) == before  # nothing new beside the sources


def test_a_numba_cache_dir_set_by_the_user_is_kept(tmp_path: Path) -> None:
    from voltarm.kernels import _sources_digest

    mine = tmp_path / "mine"
    out = _python("from voltarm.kernels import cache_dir; print(cache_dir())",
                  _env(NUMBA_CACHE_DIR=str(mine)))  # fmt: skip
    assert Path(out.strip()) == mine / f"voltarm-{_sources_digest()}"  # per source version


def test_importing_the_cli_imports_no_heavy_library() -> None:
    code = (
        "import sys, voltarm.cli\n"
        "heavy = ['numba', 'pinocchio', 'yourdfpy', 'trimesh', 'matplotlib', 'scipy', 'dask',\n"
        "         'meshcat', 'optuna', 'numpy']\n"
        "print(' '.join(m for m in heavy if m in sys.modules))\n"
    )
    assert _python(code, _env()).strip() == ""


@pytest.mark.slow
def test_a_run_of_a_known_urdf_does_not_import_the_urdf_parser(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "from voltarm.config import load_config\n"
        "from voltarm.experiment import build_robot\n"
        f"loaded = load_config({str(CONFIGS / 'scara_sim1.yaml')!r})\n"
        "build_robot(loaded)\n"  # the first time: parsed and validated by yourdfpy
        "print('yourdfpy' in sys.modules)\n"
    )
    env = _env(VOLTARM_URDF_CACHE=str(tmp_path / "urdf"))
    assert _python(code, env).strip() == "True"
    assert len(list((tmp_path / "urdf").glob("*.json"))) == 1
    assert _python(code, env).strip() == "False"  # the second: from the cache


@pytest.mark.parametrize("cached", [False, True])
def test_run_says_when_it_compiles_the_kernels(
    cached: bool, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    import voltarm.warmup

    monkeypatch.setattr(voltarm.warmup, "kernels_cached", lambda: cached)
    code = cli.main(["run", str(CONFIGS / "scara_sim1.yaml"), "--out", str(tmp_path),
                     "--set", "duration=0.05", "--no-figures", "--no-playback"])  # fmt: skip
    assert code == 0
    out = capsys.readouterr()
    said = "compiling the simulation kernels, first run only" in out.out
    assert said != cached
    assert "ETA" not in out.err


def test_warmup_command_leaves_the_kernels_cached(capsys: pytest.CaptureFixture) -> None:
    from voltarm.warmup import kernels_cached

    assert cli.main(["warmup"]) == 0
    out = capsys.readouterr().out
    assert "compiling the simulation kernels into" in out and "kernels ready in" in out
    assert kernels_cached()


@pytest.mark.parametrize("cached", [False, True])
def test_a_local_study_compiles_the_kernels_once_before_its_workers(
    cached: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    import voltarm.experiment
    import voltarm.warmup

    built: list[str | None] = []
    real = voltarm.experiment.Experiment.build

    def spy(loaded: LoadedConfig) -> Experiment:
        built.append(loaded.config.name)
        return real(loaded)

    monkeypatch.setattr(voltarm.warmup, "kernels_cached", lambda: cached)
    monkeypatch.setattr(voltarm.experiment.Experiment, "build", staticmethod(spy))
    lines: list[str] = []
    voltarm.warmup.compile_before_workers(
        str(CONFIGS / "scara_sim1.yaml"), {"controller.alpha": 0.1}, log=lines.append
    )
    assert built == ([] if cached else ["scara_sim1"])
    assert bool(lines) != cached
    # a point that does not build is left to the workers to record
    voltarm.warmup.compile_before_workers(
        str(CONFIGS / "scara_sim1.yaml"), {"controller.kp": -1.0}, log=lines.append
    )


@pytest.mark.parametrize("mine", [None, "2"])
def test_the_command_line_runs_openblas_on_one_thread_unless_the_user_chose(
    mine: str | None,
) -> None:
    # set before numpy is imported, so that numpy's and scipy's OpenBLAS start one thread
    code = (
        "import os, sys, voltarm.cli\n"
        "assert 'numpy' not in sys.modules\n"
        "try:\n"
        "    voltarm.cli.main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(os.environ.get('OPENBLAS_NUM_THREADS'))\n"
    )
    env = {k: v for k, v in _env().items() if k != "OPENBLAS_NUM_THREADS"}
    if mine is not None:
        env["OPENBLAS_NUM_THREADS"] = mine
    assert _python(code, env).strip().splitlines()[-1] == (mine or "1")


@pytest.mark.slow
def test_the_console_script_ends_at_once_with_the_runs_status_and_all_its_output(
    tmp_path: Path,
) -> None:
    # console() skips Python's teardown of the modules, not the output, the exit handlers or
    # the status
    def voltarm(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "voltarm.cli", *args], capture_output=True,
                              text=True, env=_env(), timeout=300)  # fmt: skip

    run = ("run", str(CONFIGS / "scara_sim1.yaml"), "--out", str(tmp_path), "--quiet",
           "--no-figures", "--no-playback")  # fmt: skip
    done = voltarm(*run, "--set", "duration=0.05")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert "status:     completed" in lines and lines[-1].startswith("run folder: ")
    folder = Path(lines[-1].removeprefix("run folder: "))
    assert {p.name for p in folder.iterdir()} >= {"results.npz", "summary.json", "config.yaml"}
    refused = voltarm(*run, "--set", "controller.kp=-1")
    assert refused.returncode == 2 and refused.stderr.startswith("voltarm: error: ")
