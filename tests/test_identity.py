"""Study identity covers every file the experiment reads, by content (issue 18, item 8).

After a motor table, a URDF or a mesh is edited in place (same path), a resumed sweep refuses to
mix its old points with new ones, a sweep point that names the edited file itself is recomputed,
and a resumed tune refuses to mix the trials of two plants. Real sweeps and tunes on one real
local Dask worker, shared by the tests of this module.
"""

from __future__ import annotations

import csv
import json
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from conftest import CONFIGS, SCARA_MOTORS, SCARA_URDF
from voltarm.cli import main
from voltarm.config import load_config
from voltarm.studies.identity import experiment_files

SCARA = CONFIGS / "scara_sim1.yaml"


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:  # fmt: skip
        yield cluster.scheduler_address


def _experiment(folder: Path) -> Path:
    """Simulation 1 with its own copies of the URDF and the motor table."""
    folder.mkdir(exist_ok=True)
    shutil.copy(SCARA_URDF, folder / "scara.urdf")
    shutil.copy(SCARA_MOTORS, folder / "motors.yaml")
    shutil.copy(SCARA_MOTORS, folder / "other.yaml")
    raw = yaml.safe_load(SCARA.read_text())
    raw["robot"]["urdf"] = "scara.urdf"
    raw["motors"] = "motors.yaml"
    raw["outputs"] = {"figures": False, "playback": False}
    path = folder / "exp.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _edit_motors(path: Path, factor: float = 1.5) -> None:
    """Edit the motor table in place: every resistance scaled."""
    table = yaml.safe_load(path.read_text())
    table["R"] = (
        [float(r) * factor for r in table["R"]]
        if isinstance(table["R"], list)
        else (float(table["R"]) * factor)
    )
    path.write_text(yaml.safe_dump(table))


def _sweep(tmp: Path, grid: dict[str, list[Any]], scheduler: str, capsys: Any) -> tuple[int, str]:
    common = {"duration": 0.1, "monitor.stability_check": "off"}
    spec = {"name": "sw", "config": "exp.yaml", "common": common, "grid": grid}
    path = tmp / "sw.yaml"
    path.write_text(yaml.safe_dump(spec))
    rc = main(["sweep", str(path), "--out", str(tmp / "out"), "--quiet", "--scheduler", scheduler])
    return rc, capsys.readouterr().err


def _rows(tmp: Path) -> list[dict[str, str]]:
    with (tmp / "out" / "sw" / "table.csv").open() as fh:
        return [r for r in csv.DictReader(fh) if not next(iter(r.values())).startswith("#")]


def test_files_by_content_urdf_meshes_motors(tmp_path: Path) -> None:
    exp = _experiment(tmp_path)
    mesh = tmp_path / "part.stl"
    mesh.write_text("solid p\nendsolid p\n")
    urdf = tmp_path / "scara.urdf"
    urdf.write_text(
        urdf.read_text().replace(
            "<visual>",
            '<visual><geometry><mesh filename="part.stl"/></geometry></visual><visual>',
            1,
        )
    )
    before = experiment_files(load_config(exp))
    assert set(before) == {str(urdf), str(mesh), str(tmp_path / "motors.yaml")}
    edits = {
        mesh: lambda: mesh.write_text("solid q\nendsolid q\n"),
        urdf: lambda: urdf.write_text(urdf.read_text() + "\n<!-- edited -->\n"),
        tmp_path / "motors.yaml": lambda: _edit_motors(tmp_path / "motors.yaml"),
    }
    for path, edit in edits.items():
        old = experiment_files(load_config(exp))
        edit()
        new = experiment_files(load_config(exp))
        assert [p for p in new if new[p] != old[p]] == [str(path)]
    # an arm of example-robot-data: its URDF and its meshes, in the installed package
    files = experiment_files(load_config(exp, ["robot.name=ur5", "robot.urdf=null",
                                               "motors=null"]))  # fmt: skip
    assert any(p.endswith("ur5_robot.urdf") or p.endswith(".urdf") for p in files)
    assert sum(p.endswith((".stl", ".dae", ".obj")) for p in files) >= 6
    assert "missing" not in files.values()


@pytest.mark.slow
def test_sweep_resume_after_a_motor_table_edit_is_refused(
    tmp_path: Path, scheduler: str, capsys: pytest.CaptureFixture[str]
) -> None:
    _experiment(tmp_path)
    rc, err = _sweep(tmp_path, {"controller.alpha": [0.0, 0.285]}, scheduler, capsys)
    assert rc == 0, err
    before = (tmp_path / "out" / "sw" / "table.csv").read_bytes()
    _edit_motors(tmp_path / "motors.yaml")
    rc, err = _sweep(tmp_path, {"controller.alpha": [0.0, 0.285]}, scheduler, capsys)
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "holds a sweep of another experiment" in err and "motors.yaml" in err
    assert (tmp_path / "out" / "sw" / "table.csv").read_bytes() == before  # nothing mixed
    # put back as it was: the same experiment again, resumed with nothing to run
    shutil.copy(SCARA_MOTORS, tmp_path / "motors.yaml")
    rc, err = _sweep(tmp_path, {"controller.alpha": [0.0, 0.285]}, scheduler, capsys)
    assert rc == 0, err
    assert len(list((tmp_path / "out" / "sw" / "points").glob("*.json"))) == 2


def test_sweep_point_naming_an_edited_file_is_recomputed(
    tmp_path: Path, scheduler: str, capsys: pytest.CaptureFixture[str]
) -> None:
    _experiment(tmp_path)
    grid = {"motors": ["motors.yaml", "other.yaml"]}
    rc, err = _sweep(tmp_path, grid, scheduler, capsys)
    assert rc == 0, err
    first = {r["motors"]: r for r in _rows(tmp_path)}
    assert first["motors.yaml"]["tracking_rms_m"] == first["other.yaml"]["tracking_rms_m"]
    _edit_motors(tmp_path / "other.yaml", 2.0)
    rc, err = _sweep(tmp_path, grid, scheduler, capsys)
    assert rc == 0, err
    points = list((tmp_path / "out" / "sw" / "points").glob("*.json"))
    assert len(points) == 3  # the edited file's point ran again; the other was kept
    again = {r["motors"]: r for r in _rows(tmp_path)}
    assert again["motors.yaml"] == first["motors.yaml"]
    assert again["other.yaml"]["tracking_rms_m"] != first["other.yaml"]["tracking_rms_m"]
    kept = [json.loads(p.read_text()) for p in points]
    assert sum(r["point"]["motors"] == "other.yaml" for r in kept) == 2


def test_tune_resume_after_a_motor_table_edit_is_refused(
    tmp_path: Path, scheduler: str, capsys: pytest.CaptureFixture[str]
) -> None:
    exp = _experiment(tmp_path)
    args = ["tune", str(exp), "--out", str(tmp_path / "out"), "--quiet", "--scheduler",
            scheduler, "--set", "duration=0.2"]  # fmt: skip
    assert main([*args, "--trials", "1"]) == 0
    folder = tmp_path / "out" / "scara_sim1"
    trials = (folder / "trials.csv").read_text()
    capsys.readouterr()
    _edit_motors(tmp_path / "motors.yaml")
    assert main([*args, "--trials", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "different problem" in err[0] and "motors.yaml" in err[0], err
    assert (folder / "trials.csv").read_text() == trials  # no trial of the other plant
