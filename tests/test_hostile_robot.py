"""Hostile robots (issue 18, items 3 to 6 and 13): arms with no active joint, malformed URDFs
whose parsers print, mesh paths that leave their folder, and a URDF cache with planted entries.

Most tests call ``voltarm.cli.main`` in-process with ``capfd``, which captures file descriptor
2 itself (where urdfdom's C++ errors go), so "one line on stderr" counts everything printed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from conftest import CONFIGS, ROOT, SCARA_URDF
from voltarm import Robot
from voltarm.cli import main
from voltarm.errors import MalformedURDFError, MeshPathError, UnsupportedJointError
from voltarm.robot import urdf_cache
from voltarm.robot.urdf_check import check_urdf
from voltarm.robot.urdf_description import URDFDescription

SCARA = CONFIGS / "scara_sim1.yaml"
FAST = ["--quiet", "--no-figures", "--set", "duration=0.05"]
LINK = (
    '<link name="{name}"><inertial><origin xyz="0.2 0 0"/><mass value="{mass}"/>'
    '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>{visual}'
    "</link>"
)
JOINT = (
    '<joint name="{name}" type="{type}"><parent link="{parent}"/><child link="{child}"/>'
    '<origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>'
    '<limit lower="-3" upper="3" effort="10" velocity="2"/>{mimic}</joint>'
)


@pytest.fixture(autouse=True)
def _own_urdf_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    cache = tmp_path / "urdf-cache"
    monkeypatch.setenv("VOLTARM_URDF_CACHE", str(cache))
    return cache


def _cli(capfd: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    try:
        rc = main(list(args))
    except SystemExit as exc:
        rc = int(exc.code or 0)
    out, err = capfd.readouterr()
    return rc, out, err


def _one_line(rc: int, err: str, needle: str) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith("voltarm: error: ") and needle in lines[0], err


def _arm(folder: Path, *, mass: str = "1", visual: str = "", mimic: bool = False,
         kind: str = "revolute", name: str = "arm.urdf") -> Path:  # fmt: skip
    """A two-link arm (joints j1, j2 and a fixed tool), written into ``folder``."""
    follow = '<mimic joint="j1" multiplier="2"/>' if mimic else ""
    body = "".join([
        '<link name="base"/>',
        JOINT.format(name="j1", type=kind, parent="base", child="l1", mimic=""),
        LINK.format(name="l1", mass=mass, visual=visual),
        JOINT.format(name="j2", type=kind, parent="l1", child="l2", mimic=follow),
        LINK.format(name="l2", mass="1", visual=""),
        JOINT.format(name="tip", type="fixed", parent="l2", child="tool", mimic=""),
        '<link name="tool"/>',
    ])  # fmt: skip
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(f'<robot name="arm">{body}</robot>')
    return path


def _config(folder: Path, urdf: Path, **robot: object) -> Path:
    raw = yaml.safe_load(SCARA.read_text())
    raw["robot"] = {"urdf": str(urdf), "end_effector": "tool", "initial": {"q": [0.3, 1.2]},
                    **robot}  # fmt: skip
    raw["controller"] = {"type": "fuzzy_task_space", "gains": "auto"}
    raw["motors"] = None
    raw["task"] = {"type": "position", "axes": "xy"}
    raw["trajectory"] = {"type": "circle", "relative": True, "center": [0, 0, 0],
                         "radius": 0.01, "period": 6.0}  # fmt: skip
    path = folder / "exp.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


# --- item 5: no active joint -------------------------------------------------------------------

ALL_LOCKED = ["--set", "robot.locked_joints={joint1: 0, joint2: 0, joint3: 0.1, joint4: 0}",
              "--set", "robot.initial={q: neutral}"]  # fmt: skip


@pytest.mark.slow
def test_an_arm_with_every_joint_locked_is_refused_not_a_segfault(tmp_path: Path) -> None:
    res = subprocess.run(
        [sys.executable, "-m", "voltarm.cli", "run", str(SCARA), "--out", str(tmp_path / "o"),
         *FAST, "--no-playback", *ALL_LOCKED],
        capture_output=True, text=True, timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
    )  # fmt: skip
    _one_line(res.returncode, res.stderr, "leaves no active joint: every movable joint is locked")
    assert not (tmp_path / "o").exists()  # no run folder, nor an empty --out


def test_every_command_refuses_an_arm_with_no_active_joint(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    rc, _, err = _cli(capfd, "check", str(SCARA), *ALL_LOCKED)
    _one_line(rc, err, "every movable joint is locked ('joint1', 'joint2', 'joint3', 'joint4')")
    locks = [a for j in range(1, 5) for a in ("--lock", f"joint{j}=0")]
    rc, _, err = _cli(capfd, "info", str(SCARA_URDF), *locks)
    _one_line(rc, err, "leaves no active joint")

    urdf = _arm(tmp_path, kind="fixed")
    config = _config(tmp_path, urdf)
    for command in (["run", str(config), "--out", str(tmp_path / "o"), *FAST],
                    ["check", str(config)], ["info", str(urdf)]):  # fmt: skip
        rc, _, err = _cli(capfd, *command)
        _one_line(rc, err, "leaves no active joint: its joints are all fixed")
    assert not (tmp_path / "o").exists() or not list((tmp_path / "o").iterdir())


# --- items 6 and 13: one line on stderr --------------------------------------------------------


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda t: t.replace('<link name="l2">', '<link name="l1">'), "link 'l1' is not unique"),
        (lambda t: t.replace('<child link="l2"/>', '<child link="ghost"/>')
         .replace('<link name="l2">', '<link name="ghost2">'),
         "child link [ghost] of joint [j2] not found"),
        (lambda t: t.replace('<axis xyz="0 0 1"/>', '<axis xyz="nan 0 1"/>', 1), "axis"),
        (lambda t: t.replace('effort="10"', 'effort="lots"', 1), "lots"),
        (lambda t: t.replace('<robot name="arm">', "<robot>"), "<robot> has no name"),
        (lambda t: t[:-20], "XML does not parse"),
    ],
    ids=["duplicate-link", "missing-child", "nan-axis", "bad-number", "no-name", "truncated"],
)  # fmt: skip
def test_a_malformed_urdf_prints_one_line(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], edit: Callable[[str], str], needle: str
) -> None:
    urdf = _arm(tmp_path)
    urdf.write_text(edit(urdf.read_text()))
    rc, _, err = _cli(capfd, "info", str(urdf), "--end-effector", "tool")
    _one_line(rc, err, needle)
    rc, _, err = _cli(capfd, "run", str(_config(tmp_path, urdf)), "--out", str(tmp_path / "o"),
                      *FAST)  # fmt: skip
    _one_line(rc, err, needle)


@pytest.mark.parametrize(
    ("content", "needle"),
    [(os.urandom(300), "Failed to determine STL storage representation"),
     (b"<COLLADA>no</COLLADA>", "Collada")],
    ids=["stl", "dae"],
)  # fmt: skip
def test_a_mesh_assimp_cannot_read_prints_one_line(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], content: bytes, needle: str
) -> None:
    suffix = ".stl" if needle.startswith("Failed") else ".dae"
    (tmp_path / f"broken{suffix}").write_bytes(content)
    visual = f'<visual><geometry><mesh filename="broken{suffix}"/></geometry></visual>'
    urdf = _arm(tmp_path, visual=visual)
    rc, out, err = _cli(capfd, "run", str(_config(tmp_path, urdf)), "--out", str(tmp_path / "o"),
                        *FAST)  # fmt: skip
    _one_line(rc, err, needle)
    assert "its visual geometry cannot be loaded" in err and "assimp.cpp" not in err
    assert "ticks" not in out  # refused before the run


def test_numpy_warnings_do_not_reach_the_user(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    urdf = tmp_path / "weak.urdf"  # an effort limit that sizes a gear of 1e-300: overflows
    urdf.write_text(SCARA_URDF.read_text().replace('effort="650"', 'effort="1e-300"'))
    rc, _, err = _cli(capfd, "run", str(SCARA), "--out", str(tmp_path / "o"), *FAST,
                      "--no-playback", "--set", f"robot.urdf={urdf}",
                      "--set", "motors=null")  # fmt: skip
    assert "RuntimeWarning" not in err and "encountered" not in err, err
    assert all(line.startswith("voltarm: ") for line in err.splitlines() if line.strip()), err
    assert rc in (0, 2, 3)


# --- item 3: mesh paths stay inside the URDF's folder or a package folder -----------------------


def _stl_triangle(path: Path) -> None:
    """A binary STL of one triangle."""
    import struct

    path.write_bytes(b"\0" * 80 + struct.pack("<I", 1)
                     + struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0))  # fmt: skip


def _escaping_meshes(tmp_path: Path) -> tuple[Path, list[str]]:
    """A secret mesh outside the robot's folder, and mesh paths that lead to it."""
    secret = tmp_path / "outside" / "secret.stl"
    secret.parent.mkdir()
    secret.write_bytes(b"solid secret\nendsolid secret\n")
    robot = tmp_path / "robot"
    (robot / "pkgs" / "pkg").mkdir(parents=True)
    (robot / "inside.stl").symlink_to(secret)
    return robot, [
        str(secret),  # absolute
        f"file://{secret}",
        "../outside/secret.stl",  # relative, up and out
        "package://pkg/../../../outside/secret.stl",  # out of the package folder
        "inside.stl",  # a link in the URDF's folder that leads out
        "/etc/passwd",
    ]


@pytest.mark.parametrize("playback", [True, False])
def test_a_mesh_path_that_leaves_its_folders_is_refused(
    tmp_path: Path, capfd: pytest.CaptureFixture[str], playback: bool
) -> None:
    robot, paths = _escaping_meshes(tmp_path)
    for i, mesh in enumerate(paths):
        visual = f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>'
        urdf = _arm(robot, visual=visual, name=f"arm{i}.urdf")
        config = _config(robot, urdf, package_dirs=[str(robot / "pkgs")])
        out = tmp_path / "o"
        rc, _, err = _cli(capfd, "run", str(config), "--out", str(out), *FAST,
                          *([] if playback else ["--no-playback"]))  # fmt: skip
        _one_line(rc, err, f"mesh {mesh!r} leads to")
        assert "outside the URDF's folder and its package folders" in err
        assert not out.exists() or not list(out.rglob("*secret*"))
        with pytest.raises(MeshPathError):
            Robot.from_urdf(urdf, "tool", package_dirs=[robot / "pkgs"])


def test_meshes_inside_the_urdf_folder_or_a_declared_package_folder_are_used(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    shared = tmp_path / "common"
    shared.mkdir()
    _stl_triangle(shared / "box.stl")
    robot = tmp_path / "robot"
    robot.mkdir()
    _stl_triangle(robot / "own.stl")
    visual = (
        '<visual><geometry><mesh filename="own.stl" scale="0.1 0.1 0.1"/></geometry></visual>'
        '<visual><geometry><mesh filename="../common/box.stl" scale="0.1 0.1 0.1"/></geometry>'
        "</visual>"
    )
    urdf = _arm(robot, visual=visual)
    with pytest.raises(MeshPathError, match=r"box\.stl"):  # ../common is not declared
        Robot.from_urdf(urdf, "tool")
    config = _config(robot, urdf, package_dirs=[str(shared)])
    rc, _, err = _cli(capfd, "run", str(config), "--out", str(tmp_path / "o"), *FAST)
    assert rc in (0, 3), err
    (folder,) = (tmp_path / "o").iterdir()
    assert sorted(p.name for p in (folder / "robot" / "meshes").iterdir()) == [
        "0_own.stl", "1_box.stl",
    ]  # fmt: skip
    assert (folder / "playback.html").is_file()


# --- item 4: the URDF cache verifies its entries -------------------------------------------------


def _desc(path: Path) -> URDFDescription:
    import xml.etree.ElementTree as ET

    return URDFDescription.from_xml(str(path), ET.fromstring(path.read_bytes()))


def test_a_planted_entry_does_not_let_a_negative_mass_through(tmp_path: Path) -> None:
    good = _arm(tmp_path / "good")
    check_urdf(good, [])
    (written,) = Path(os.environ["VOLTARM_URDF_CACHE"]).glob("*.json")
    bad = _arm(tmp_path / "bad", mass="-5")
    data = bad.read_bytes()
    target = urdf_cache.path_of(data)
    assert target is not None
    # an entry copied from another URDF, then one forged with a matching digest
    for planted in (written.read_text(), json.dumps(urdf_cache.entry(data, _desc(bad)))):
        target.write_text(planted)
        with pytest.raises(MalformedURDFError, match="link 'l1' has mass -5 kg"):
            Robot.from_urdf(bad, "tool")


def test_a_planted_entry_does_not_let_an_active_mimic_through(tmp_path: Path) -> None:
    urdf = _arm(tmp_path, mimic=True)
    data = urdf.read_bytes()
    target = urdf_cache.path_of(data)
    assert target is not None
    target.parent.mkdir(parents=True)
    plain = _desc(_arm(tmp_path / "plain"))  # the same arm without the <mimic>
    forged = urdf_cache.entry(data, plain)
    target.write_text(json.dumps(forged))
    with pytest.raises(UnsupportedJointError, match="joint 'j2' mimics joint 'j1'"):
        Robot.from_urdf(urdf, "tool")
    robot = Robot.from_urdf(urdf, "tool", locked_joints={"j2": 0.0})  # locked: accepted
    assert robot.joint_names == ["j1"]


@pytest.mark.parametrize(
    "damage",
    ["garbage", "deep", "digest", "version", "link", "fifo", "folder"],
)
def test_a_damaged_entry_is_ignored_and_rewritten(tmp_path: Path, damage: str) -> None:
    urdf = _arm(tmp_path)
    data = urdf.read_bytes()
    target = urdf_cache.path_of(data)
    assert target is not None
    check_urdf(urdf, [])
    entry = json.loads(target.read_text())
    assert urdf_cache.verified(data, _desc(urdf))
    target.unlink()
    if damage == "garbage":
        target.write_bytes(os.urandom(200))
    elif damage == "deep":
        target.write_text("[" * 200_000 + "]" * 200_000)
    elif damage == "digest":
        target.write_text(json.dumps({**entry, "digest": "0" * 64}))
    elif damage == "version":
        body = {k: v for k, v in entry.items() if k != "digest"} | {"validation": 1}
        target.write_text(json.dumps({**body, "digest": urdf_cache._digest(body)}))
    elif damage == "link":
        target.symlink_to("/dev/zero")
    elif damage == "fifo":
        os.mkfifo(target)
    else:
        target.mkdir()
    assert not urdf_cache.verified(data, _desc(urdf))
    Robot.from_urdf(urdf, "tool")  # validated again (the FIFO is not opened for reading)
    if damage != "folder":  # a folder in the way: not replaced, validated every time
        assert target.is_file() and not target.is_symlink()
        assert urdf_cache.verified(data, _desc(urdf))
