"""The command line's refusals: one line on stderr and exit 2, never a traceback, for binary
files, values the loader or the loop once raised on, damaged results, bad export targets, counts
out of range; and a playback frame count capped with a note."""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import (
    FAST,
    SCARA,
    main_of,
    one_line_error,
    results_of_a_run,
)


def test_binary_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    rc, _, err = main_of(capsys, "run", str(binary), *FAST)
    one_line_error(rc, err, "not UTF-8 text")
    rc, _, err = main_of(capsys, "run", str(SCARA), *FAST, "--out", str(tmp_path),
                       "--set", f"motors={binary}")  # fmt: skip
    one_line_error(rc, err, "not UTF-8 text")
    rc, _, err = main_of(capsys, "sweep", str(binary), "--out", str(tmp_path))
    one_line_error(rc, err, "not UTF-8 text")


@pytest.mark.parametrize(
    "assignment, needle",
    [
        ("controller.alpha=.inf", "finite"),
        ("controller.membership={e: {center: 0.1, width: .inf}, ed: 0.5, edd: 5.0}", "finite"),
        ("sampling_period=1e-9", "ticks"),
        ("sampling_period=1e-320", "out of range"),  # below the magnitudes computed with
        ("monitor.path_samples=1000000000", "path_samples"),
        ("integration.substeps=1000000000", "substeps"),
    ],
)
def test_values_that_raised(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], assignment: str, needle: str
) -> None:
    rc, _, err = main_of(capsys, "run", str(SCARA), "--out", str(tmp_path), "--quiet",
                       "--no-figures", "--no-playback", "--set", assignment)  # fmt: skip
    one_line_error(rc, err, needle)


@pytest.mark.parametrize("damage", ["truncated", "empty", "not_a_zip", "no_meta"])
@pytest.mark.parametrize("command", ["play", "export"])
def test_damaged_results(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], damage: str, command: str
) -> None:
    folder = results_of_a_run(tmp_path, capsys)
    npz = folder / "results.npz"
    data = npz.read_bytes()
    if damage == "truncated":
        npz.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        npz.write_bytes(b"")
    elif damage == "not_a_zip":
        npz.write_bytes(b"hello" * 100)
    else:
        np.savez(npz, t=np.zeros(3))
    extra = ["--html", str(tmp_path / "p.html")] if command == "export" else ["--loops", "1"]
    rc, _, err = main_of(capsys, command, str(folder), *extra)
    one_line_error(rc, err, "results")


def test_export_targets_and_fps(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = results_of_a_run(tmp_path, capsys)
    rc, _, err = main_of(capsys, "export", str(folder), "--html", str(tmp_path))
    one_line_error(rc, err, "is a folder")
    rc, _, err = main_of(capsys, "export", str(folder), "--html", str(tmp_path / "no" / "p.html"))
    one_line_error(rc, err, "does not exist")
    rc, _, err = main_of(capsys, "export", str(folder), "--html", str(tmp_path / "p.html"),
                       "--fps", "inf")  # fmt: skip
    assert rc == 2 and "finite number > 0" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "args, needle",
    [
        (["sweep", "S", "--workers", "0"], "at least 1"),
        (["sweep", "S", "--workers", "-1"], "at least 1"),
        (["tune", "C", "--trials", "1", "--batch", "0"], "at least 1"),
        (["sweep", "S", "--limit", "-1"], "at least 0"),
        (["play", "R", "--loops", "-1"], "at least 0"),
        (["run", "C", "--live-fps", "0"], "> 0"),
    ],
)
def test_counts_refused(capsys: pytest.CaptureFixture[str], args: list[str], needle: str) -> None:
    rc, _, err = main_of(capsys, *args)
    assert rc == 2 and needle in err and "Traceback" not in err


def test_playback_frame_count_capped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = results_of_a_run(tmp_path, capsys)
    start = time.monotonic()
    rc, out, err = main_of(capsys, "export", str(folder), "--html", str(tmp_path / "p.html"),
                         "--fps", "1e6")  # fmt: skip
    assert rc == 0, err
    assert time.monotonic() - start < 30
    frames = int(re.search(r"(\d+) frames", out).group(1))  # type: ignore[union-attr]
    assert frames <= 51 and "lowered" in err
