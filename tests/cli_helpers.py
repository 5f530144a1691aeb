"""What the command-line tests share: calling ``voltarm.cli.main`` in-process, the one-line
refusal they expect, and copies of the SCARA config and URDF to damage."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from conftest import CONFIGS, SCARA_MOTORS, SCARA_URDF
from voltarm.cli import main

SCARA = CONFIGS / "scara_sim1.yaml"
#: A short, quiet run that writes no figures and no playback.
FAST = ["--quiet", "--no-figures", "--no-playback", "--set", "duration=0.05"]


def main_of(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """Run ``voltarm ARGS`` in-process: its exit status, stdout and stderr."""
    try:
        rc = main(list(args))
    except SystemExit as exc:  # argparse refusals
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return rc, out, err


def one_line_error(rc: int, err: str, needle: str = "") -> None:
    """Assert a refusal: exit 2, no traceback, one to three lines on stderr naming ``needle``."""
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert 1 <= len(lines) <= 3, err
    assert needle in err, err


def scara_copy(tmp_path: Path, mutate: dict[str, object] | None = None) -> Path:
    """The Simulation 1 config written to ``tmp_path`` with absolute robot paths and ``mutate``."""
    raw = yaml.safe_load(SCARA.read_text())
    raw["robot"]["urdf"] = str(SCARA_URDF)
    raw["motors"] = str(SCARA_MOTORS)
    raw.update(mutate or {})
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def urdf_with(tmp_path: Path, old: str, new: str, name: str = "arm.urdf") -> Path:
    """The SCARA URDF with the first ``old`` replaced by ``new``, written to ``tmp_path``."""
    text = SCARA_URDF.read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def file_tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` and its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def results_of_a_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    """The folder of a short Simulation 1 run under ``tmp_path/runs``."""
    rc, _, err = main_of(capsys, "run", str(SCARA), "--out", str(tmp_path / "runs"), *FAST)
    assert rc == 0, err
    (folder,) = (tmp_path / "runs").iterdir()
    return folder
