"""Study folders are created fresh or resumed only when they are of the same kind (issue 18,
item 3): never through a symbolic link, never into a run folder or another kind of study.

Each refusal is one line on stderr with exit status 2, before anything is written: the folder
the link points to stays empty, and the run folder stays byte-identical.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from conftest import CONFIGS
from voltarm.cli import main

SCARA = CONFIGS / "scara_sim1.yaml"


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    try:
        rc = main(list(args))
    except SystemExit as exc:
        rc = int(exc.code or 0)
    return rc, capsys.readouterr().err


def _refused(rc: int, err: str, needle: str) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith("voltarm: error: ") and needle in lines[0], err


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _spec(tmp_path: Path, name: str) -> Path:
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(yaml.safe_dump({
        "name": name, "config": str(SCARA),
        "common": {"duration": 0.05, "outputs.figures": False, "outputs.playback": False},
        "grid": {"controller.alpha": [0.1, 0.2]},
    }))  # fmt: skip
    return spec


def _sweep(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, out: Path, name: str
) -> tuple[int, str]:
    return _cli(capsys, "sweep", str(_spec(tmp_path, name)), "--out", str(out), "--quiet",
                "--workers", "1")  # fmt: skip


def _tune(capsys: pytest.CaptureFixture[str], out: Path, name: str) -> tuple[int, str]:
    return _cli(capsys, "tune", str(SCARA), "--trials", "1", "--workers", "1", "--quiet",
                "--out", str(out), "--name", name, "--set", "duration=0.05")  # fmt: skip


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_a_link_planted_at_the_study_folder_is_not_followed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "study").symlink_to(elsewhere)
    rc, err = (
        _sweep(capsys, tmp_path, out, "study")
        if command == "sweep"
        else _tune(capsys, out, "study")
    )
    _refused(rc, err, "is a symbolic link: a study is never written through a link")
    assert not list(elsewhere.iterdir())
    (out / "study").unlink()
    (out / "study").symlink_to(tmp_path / "nowhere")  # a dangling link: not created through
    rc, err = (
        _sweep(capsys, tmp_path, out, "study")
        if command == "sweep"
        else _tune(capsys, out, "study")
    )
    _refused(rc, err, "is a symbolic link")
    assert not (tmp_path / "nowhere").exists()


@pytest.fixture()
def run_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    out = tmp_path / "out"
    rc, err = _cli(capsys, "run", str(SCARA), "--out", str(out), "--quiet", "--no-figures",
                   "--no-playback", "--set", "duration=0.05")  # fmt: skip
    assert rc == 0, err
    (folder,) = out.iterdir()
    return folder


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_a_study_named_like_a_run_folder_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], run_folder: Path, command: str
) -> None:
    before = _tree(run_folder)
    out, name = run_folder.parent, run_folder.name
    rc, err = (
        _sweep(capsys, tmp_path, out, name) if command == "sweep" else _tune(capsys, out, name)
    )
    _refused(rc, err, "is a run folder of `voltarm run` (it holds results.npz)")
    assert _tree(run_folder) == before


def test_a_study_resumes_only_into_a_folder_of_its_kind(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    (out / "tuning").mkdir(parents=True)
    (out / "tuning" / "study.journal").write_text("")
    (out / "sweeping").mkdir()
    (out / "sweeping" / "sweep.json").write_text("{}")
    (out / "other").mkdir()
    (out / "other" / "notes.txt").write_text("mine")
    rc, err = _sweep(capsys, tmp_path, out, "tuning")
    _refused(rc, err, "is not a sweep folder (it has no sweep.json)")
    rc, err = _tune(capsys, out, "sweeping")
    _refused(rc, err, "is not a tune folder (it has no study.journal)")
    for run in (
        lambda: _sweep(capsys, tmp_path, out, "other"),
        lambda: _tune(capsys, out, "other"),
    ):
        rc, err = run()
        _refused(rc, err, "exists and is not a")
    assert (out / "other" / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in (out / "tuning").iterdir()) == ["study.journal"]
    assert sorted(p.name for p in (out / "sweeping").iterdir()) == ["sweep.json"]
    (out / "file").write_text("x")
    rc, err = _sweep(capsys, tmp_path, out, "file")
    _refused(rc, err, "is a file")


def test_a_study_folder_holding_a_link_is_not_resumed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    victim.write_text("precious")
    folder = out / "shared"
    (folder / "points").mkdir(parents=True)
    (folder / "sweep.json").write_text("{}")
    (folder / "table.md").symlink_to(victim)  # e.g. from a shared archive
    rc, err = _sweep(capsys, tmp_path, out, "shared")
    _refused(rc, err, "holds a symbolic link, 'table.md'")
    assert victim.read_text() == "precious"
