"""A run's folder: refused before the run when it cannot be written whole, nothing written
outside ``--out``, nothing thrown away when a product fails, and everything a run needs copied
into it (the URDF, its meshes, the motors, the resolved config)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from cli_helpers import (
    FAST,
    SCARA,
    file_tree,
    main_of,
    one_line_error,
    results_of_a_run,
    scara_copy,
    urdf_with,
)
from voltarm.runs import clean_stale_partials, load_run


def test_missing_mesh_refused_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    urdf = urdf_with(tmp_path, "<visual>", '<visual><geometry><mesh filename="gone.stl"/>'
                      "</geometry></visual><visual>")  # fmt: skip
    rc, out, err = main_of(capsys, "run", str(SCARA), "--out", str(tmp_path / "o"), "--quiet",
                         "--set", f"robot.urdf={urdf}", "--set", "duration=0.05")  # fmt: skip
    one_line_error(rc, err, "gone.stl")
    assert "ticks" not in out  # refused before the simulation
    assert not (tmp_path / "o").exists()  # nor an empty folder


def test_failed_product_is_recorded_and_the_run_kept(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import voltarm.viz

    def broken(*args: object, **kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(voltarm.viz, "export_html", broken)
    rc, _out, err = main_of(capsys, "run", str(SCARA), "--out", str(tmp_path), "--quiet",
                         "--no-figures", "--set", "duration=0.05")  # fmt: skip
    assert rc == 0, err
    (folder,) = tmp_path.iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["products"]["playback.html"].startswith("failed: OSError")
    assert "playback.html not written" in err and "Traceback" not in err
    assert (folder / "results.npz").is_file() and (folder / "config.yaml").is_file()
    assert not (folder / "playback.html").exists()
    assert len(load_run(folder)[0]) == 50


def test_out_that_is_a_file_refused_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "afile").write_text("x")
    rc, out, err = main_of(capsys, "run", str(SCARA), "--out", str(tmp_path / "afile"), *FAST)
    one_line_error(rc, err, "is a file, not a folder")
    assert "ticks" not in out


def test_compare_validates_every_variant_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = {
        "name": "cmp",
        "scenarios": {"s1": {"config": str(SCARA), "set": {"duration": 0.05}}},
        "variants": {"paper": {}, "bad": {"controller.kd": -1.0}},
    }
    path = tmp_path / "cmp.yaml"
    path.write_text(yaml.safe_dump(spec))
    rc, out, err = main_of(capsys, "compare", str(path), "--out", str(tmp_path / "o"))
    one_line_error(rc, err, "s1 / bad")
    assert "compare: s1 / paper" not in out  # no run was started, none is lost


@pytest.mark.parametrize("name", ["/../../../tmp/elsewhere", "../x", "a/b", "..", ".hidden"])
def test_run_name_cannot_leave_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    rc, _, err = main_of(capsys, "run", str(SCARA), "--out", str(tmp_path / "o"), *FAST,
                       "--set", f"name={name}")  # fmt: skip
    one_line_error(rc, err, "cannot be a folder name: a name is letters")
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    assert not Path("/tmp/elsewhere").exists()


@pytest.mark.parametrize("kind", ["compare", "sweep"])
def test_study_names_cannot_leave_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str
) -> None:
    for name in ("../../x", str(tmp_path / "abs")):
        if kind == "compare":
            spec = {"name": name, "scenarios": {"s": {"config": str(SCARA)}},
                    "variants": {"v": {}}}  # fmt: skip
        else:
            spec = {"name": name, "config": str(SCARA), "grid": {"controller.alpha": [0.0]}}
        path = tmp_path / "spec.yaml"
        path.write_text(yaml.safe_dump(spec))
        rc, _, err = main_of(capsys, kind, str(path), "--out", str(tmp_path / "o"))
        one_line_error(rc, err, "cannot be a folder name")
    assert not (tmp_path / "abs").exists() and not (tmp_path.parent / "x").exists()


def test_tune_name_cannot_leave_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = main_of(capsys, "tune", str(SCARA), "--trials", "1", "--out", str(tmp_path),
                       "--name", "../escape")  # fmt: skip
    one_line_error(rc, err, "cannot be a folder name")
    assert not (tmp_path.parent / "escape").exists()


def test_stale_partial_folders_are_cleaned(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / ".scara_sim1_x.abc.partial"
    stale.mkdir()
    (stale / ".owner").write_text(str(dead.pid))
    (stale / "results.npz").write_bytes(b"trunc")
    ours = tmp_path / ".other.def.partial"
    ours.mkdir()
    (ours / ".owner").write_text(str(os.getppid()))  # a live process: left alone
    rc, _, err = main_of(capsys, "run", str(SCARA), "--out", str(tmp_path), *FAST)
    assert rc == 0, err
    assert not stale.exists() and ours.exists()
    assert clean_stale_partials(tmp_path) == []


@pytest.mark.parametrize("target", ["results.npz", "summary.json", "config.yaml"])
def test_export_refuses_the_runs_own_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], target: str
) -> None:
    folder = results_of_a_run(tmp_path, capsys)
    before = file_tree(folder)
    rc, _, err = main_of(capsys, "export", str(folder), "--html", str(folder / target))
    one_line_error(rc, err, "would overwrite")
    assert file_tree(folder) == before


def test_run_folder_is_a_whole_record(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "src"
    src.mkdir()
    mesh = src / "meshes" / "part.stl"
    mesh.parent.mkdir()
    mesh.write_text("solid p\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.01 0 0\n"
                    "vertex 0 0.01 0\nendloop\nendfacet\nendsolid p\n")  # fmt: skip
    urdf = urdf_with(src, "<visual>", '<visual><geometry><mesh filename="meshes/part.stl"/>'
                      "</geometry></visual><visual>")  # fmt: skip
    config = scara_copy(tmp_path)
    rc, _, err = main_of(capsys, "run", str(config), "--out", str(tmp_path / "runs"), "--quiet",
                       "--no-figures", "--no-playback", "--set", "duration=0.05",
                       "--set", f"robot.urdf={urdf}", "--set", "motors=null")  # fmt: skip
    assert rc == 0, err
    (folder,) = (tmp_path / "runs").iterdir()
    assert (folder / "robot" / "robot.urdf").is_file()
    motors = yaml.safe_load((folder / "robot" / "motors.yaml").read_text())
    assert set(motors) >= {"R", "L", "Kb", "Km", "J", "B", "r", "v_max"}
    assert list((folder / "robot" / "meshes").iterdir())
    resolved = yaml.safe_load((folder / "config.yaml").read_text())
    assert resolved["outputs"]["record_every"] == "auto" and "path_samples" in resolved["monitor"]
    # the source goes away: export still works from the run folder's own copy
    urdf.unlink()
    mesh.unlink()
    rc, _out, err = main_of(capsys, "export", str(folder), "--html", str(tmp_path / "p.html"))
    assert rc == 0, err
    assert (tmp_path / "p.html").stat().st_size > 1000


@pytest.mark.parametrize(
    "assignment, needle",
    [("robot.urdf=/no/such/arm.urdf", "URDF not found"),
     ("integration.substeps=1", "unstable for this plant")],
)  # fmt: skip
def test_a_run_refused_after_loading_leaves_no_empty_out_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], assignment: str, needle: str
) -> None:
    out = tmp_path / "runs"
    sets = ["--set", assignment, "--set", "motors.L=1e-6"] if "substeps" in assignment else [
        "--set", assignment]  # fmt: skip
    rc, _, err = main_of(capsys, "run", str(SCARA), "--out", str(out), *FAST, *sets)
    one_line_error(rc, err, needle)
    assert not out.exists()
    # below a file, the folder cannot be made: refused before the run, naming the file
    (tmp_path / "afile").write_text("")
    rc, out_text, err = main_of(capsys, "run", str(SCARA), "--out", str(tmp_path / "afile" / "x"),
                                *FAST)  # fmt: skip
    one_line_error(rc, err, "afile' is a file")
    assert "ticks" not in out_text
