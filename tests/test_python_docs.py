"""The Python examples of docs/python.md (and of the README) run as written (issue 20, item 7):
every ```python block, in order, in one namespace, in a copy of the repository's configs and
robots, so that what a notebook user copies works."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


def _blocks(page: Path) -> list[str]:
    return BLOCK.findall(page.read_text())


def _in_a_copy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for folder in ("configs", "robots"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    monkeypatch.chdir(tmp_path)


@pytest.mark.slow
def test_the_python_page_runs_as_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    blocks = _blocks(ROOT / "docs" / "python.md")
    assert len(blocks) >= 6
    _in_a_copy(tmp_path, monkeypatch)
    namespace: dict[str, object] = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"docs/python.md block {i + 1}", "exec"), namespace)
    out = capsys.readouterr().out
    assert "scara_sim1 2.0 0.001" in out
    assert (tmp_path / "error.png").stat().st_size > 0
    assert (tmp_path / "figures" / "tracking_error.png").is_file()
    runs = list((tmp_path / "runs").iterdir())
    assert len(runs) == 1 and (runs[0] / "results.npz").is_file()
    assert (runs[0] / "robot" / "motors.yaml").is_file()


@pytest.mark.slow
def test_the_readmes_python_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = _blocks(ROOT / "README.md")
    assert blocks
    _in_a_copy(tmp_path, monkeypatch)
    namespace: dict[str, object] = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"README.md block {i + 1}", "exec"), namespace)
