"""Meshcat playback: the exported HTML (decoded and in a real headless Chromium), the server
player, and the errors of `voltarm play` / `voltarm export`."""

from __future__ import annotations

import base64
import json
import re
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import umsgpack

import browser
from conftest import CONFIGS
from voltarm import Robot
from voltarm.sim import SimResult
from voltarm.viz import export_html

RUN_SECONDS = 3.0


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "voltarm.cli", *args], capture_output=True, text=True, timeout=300
    )


@pytest.fixture(scope="module")
def scara_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs")
    res = _cli(
        "run", str(CONFIGS / "scara_sim1.yaml"), "--out", str(out), "--quiet", "--no-figures",
        "--set", f"duration={RUN_SECONDS}",
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    (folder,) = list(out.iterdir())
    assert (folder / "playback.html").is_file()
    return folder


def decode_commands(html: Path) -> list[dict[str, Any]]:
    text = html.read_text()
    match = re.search(r"var commands = (\[.*?\]);\n", text, re.S)
    assert match, "no embedded commands"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(match.group(1))]


def animation_clips(commands: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def test_html_has_one_track_per_moving_link_with_the_frame_count(scara_run: Path) -> None:
    clips = animation_clips(decode_commands(scara_run / "playback.html"))
    links = {p.rsplit("/", 1)[1] for p in clips if p.startswith("/meshcat/voltarm/robot/")}
    assert links == {"link1", "link2", "link3", "link4"}  # base_link is fixed
    expected_frames = int(np.floor(RUN_SECONDS * 30)) + 1  # 30 frames per simulated second
    for path, clip in clips.items():
        if not path.startswith("/meshcat/voltarm/robot/"):
            continue
        tracks = {t["name"]: t for t in clip["tracks"]}
        assert set(tracks) == {".position", ".quaternion"}
        for track in tracks.values():
            assert len(track["keys"]) == expected_frames
        assert clip["fps"] == 30
    target = clips["/meshcat/voltarm/path/target"]
    assert len(target["tracks"][0]["keys"]) == expected_frames
    # The actual path grows: pieces that become visible as time passes.
    pieces = [p for p in clips if p.startswith("/meshcat/voltarm/path/actual/")]
    assert len(pieces) == int(np.ceil((expected_frames - 1) / 3))


@pytest.mark.slow
def test_export_command_writes_the_chosen_frame_rate(scara_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "ten.html"
    res = _cli("export", str(scara_run), "--html", str(out), "--fps", "10")
    assert res.returncode == 0, res.stderr
    assert "31 frames" in res.stdout and "4 moving links" in res.stdout
    clips = animation_clips(decode_commands(out))
    keys = clips["/meshcat/voltarm/robot/link2"]["tracks"][0]["keys"]
    assert len(keys) == 31
    assert out.stat().st_size < (scara_run / "playback.html").stat().st_size


def _scara_points(q: np.ndarray) -> dict[str, np.ndarray]:
    """Middles of link1 and link2 from the URDF's numbers (docs/scara.md)."""
    q1, q2 = q[0], q[1]
    elbow = np.array([0.7 * np.cos(q1), 0.7 * np.sin(q1), 0.5])
    return {
        "link1": np.array([0.35 * np.cos(q1), 0.35 * np.sin(q1), 0.53]),
        "link2": elbow + np.array([0.25 * np.cos(q1 + q2), 0.25 * np.sin(q1 + q2), 0.09]),
    }


def _view(scara_run: Path) -> tuple[SimResult, Any]:
    from voltarm.config import load_config
    from voltarm.experiment import build_robot

    result = SimResult.load(scara_run / "results.npz")
    robot = build_robot(load_config(scara_run / "config.yaml"))
    info = export_html(result, robot, scara_run / "again.html")
    return result, info


ORANGE = (242, 115, 13)  # link1 (0.95, 0.45, 0.05)
BLUE = (26, 102, 217)  # link2 (0.10, 0.40, 0.85)


def test_browser_draws_the_robot_where_it_stands(scara_run: Path) -> None:
    result, info = _view(scara_run)
    img = browser.screenshot(scara_run / "playback.html", 1500, fragment="t=0")
    points = _scara_points(result["q"][0])
    for name, rgb in (("link1", ORANGE), ("link2", BLUE)):
        px = browser.project(points[name] + info.view.shift, info.view.eye)[0]
        assert 0 < px[0] < browser.WIDTH and 0 < px[1] < browser.HEIGHT
        assert browser.color_near(img, px, rgb) > 50, f"{name} not drawn at {px}"
    # ... and nowhere near the far corner, which shows only the background.
    assert browser.color_near(img, np.array([30.0, 560.0]), ORANGE) == 0


@pytest.mark.slow
def test_browser_animation_moves_the_arm(scara_run: Path) -> None:
    result, info = _view(scara_run)
    early = browser.screenshot(scara_run / "playback.html", 300)
    late = browser.screenshot(scara_run / "playback.html", 2500)
    diff = np.any(np.abs(early.astype(int) - late.astype(int)) > 30, axis=2)
    assert diff.sum() > 500, "the two instants look the same"
    # Where they differ is where the arm moves: around link2 at the later instant.
    k = int(2.2 / result.sampling_period)
    px = browser.project(_scara_points(result["q"][k])["link2"] + info.view.shift, info.view.eye)
    x, y = np.round(px[0]).astype(int)
    assert diff[max(0, y - 60) : y + 60, max(0, x - 60) : x + 60].sum() > 50
    assert not diff[:60, :60].any()  # the background corner did not change


def _stl_cube(path: Path) -> None:
    """A binary STL of the unit cube centred at the origin (12 triangles)."""
    v = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]  # fmt: skip
    data = b"\0" * 80 + struct.pack("<I", len(faces))
    for f in faces:
        a, b, c = v[list(f)]
        n = np.cross(b - a, c - a)
        data += struct.pack("<12fH", *n, *a, *b, *c, 0)
    path.write_bytes(data)


def test_non_uniformly_scaled_mesh_stays_rigidly_animated(tmp_path: Path) -> None:
    _stl_cube(tmp_path / "cube.stl")
    (tmp_path / "arm.urdf").write_text(
        """<robot name="scaled">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <link name="l1">
    <inertial><origin xyz="0.2 0 0"/><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.2 0 0"/><geometry><mesh filename="cube.stl" scale="0.4 0.1 0.05"/>
      </geometry><material name="m"><color rgba="0.9 0.2 0.2 1"/></material></visual>
  </link>
  <joint name="tip" type="fixed"><parent link="l1"/><child link="tool"/>
    <origin xyz="0.4 0 0"/></joint>
  <link name="tool"/>
</robot>"""
    )
    robot = Robot.from_urdf(tmp_path / "arm.urdf", "tool")
    t = np.arange(200) * 0.005
    q = (1.2 * np.sin(2 * t))[:, None]
    x = np.array([robot.task_position(qi) for qi in q])
    result = SimResult(
        t, {"q": q, "X": x, "X_d": x}, np.concatenate([q[-1], [0.0, 0.0]]),
        {"sampling_period": 0.005, "experiment": "scaled"},
    )  # fmt: skip
    html = tmp_path / "scaled.html"
    export_html(result, robot, html, fps=20)
    commands = decode_commands(html)
    shape = [c for c in commands if c["type"] == "set_transform" and c["path"].endswith("/shape")]
    (matrix,) = [np.array(c["matrix"]).reshape(4, 4).T for c in shape]
    np.testing.assert_allclose(matrix[:3, :3], np.diag([0.4, 0.1, 0.05]), atol=1e-7)
    clip = animation_clips(commands)["/meshcat/voltarm/robot/l1"]
    quats = {tr["name"]: np.array([k["value"] for k in tr["keys"]]) for tr in clip["tracks"]}
    np.testing.assert_allclose(np.linalg.norm(quats[".quaternion"], axis=1), 1.0, atol=1e-9)
    # frame 10 is t = 0.5 s: a rotation of q about z
    qz = 1.2 * np.sin(2 * 0.5)
    np.testing.assert_allclose(
        quats[".quaternion"][10], [0, 0, np.sin(qz / 2), np.cos(qz / 2)], atol=1e-9
    )


@pytest.mark.slow
def test_ur5_with_meshes_exports_and_draws(tmp_path: Path) -> None:
    robot = Robot.from_example_robot_data("ur5")
    t = np.arange(300) * 0.01
    q = np.array([0.4, -1.2, 1.4, -1.0, -1.57, 0.0]) + 0.3 * np.sin(t)[:, None] * np.array(
        [1, 0.5, -0.5, 0.2, 0, 0]
    )
    x = np.array([robot.task_position(qi) for qi in q])
    result = SimResult(
        t, {"q": q, "X": x, "X_d": x}, np.concatenate([q[-1], np.zeros(12)]),
        {"sampling_period": 0.01, "experiment": "ur5 motion"},
    )  # fmt: skip
    html = tmp_path / "ur5.html"
    info = export_html(result, robot, html, fps=15)
    assert info.link_tracks == 6 and info.frames == 46
    commands = decode_commands(html)
    meshes = [c for c in commands if c["type"] == "set_object" and c["path"].endswith("/shape")]
    formats = {c["object"]["geometries"][0].get("format") for c in meshes}
    assert formats == {"dae"}  # the visual meshes, from package:// paths
    img = browser.screenshot(html, 1500, fragment="t=0")
    rgb = img.astype(int)
    grey = (rgb.max(axis=2) - rgb.min(axis=2) < 18) & (rgb.max(axis=2) > 90)
    elbow = robot.model.getFrameId("forearm_link")
    robot.task_position(q[0])
    pos = np.array(robot.data.oMf[elbow].translation)
    px = browser.project(pos + info.view.shift, info.view.eye)[0]
    x0, y0 = np.round(px).astype(int)
    assert grey[max(0, y0 - 40) : y0 + 40, max(0, x0 - 40) : x0 + 40].sum() > 100
    assert grey.sum() > 2000


@pytest.mark.slow
def test_play_refuses_a_folder_that_is_not_a_run(tmp_path: Path) -> None:
    res = _cli("play", str(tmp_path))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "is not a voltarm run folder" in res.stderr
    (tmp_path / "summary.json").write_text("{}")
    res = _cli("play", str(tmp_path))
    assert res.returncode == 2 and "has no results.npz: its results are missing" in res.stderr
    res = _cli("export", str(tmp_path / "nope"), "--html", str(tmp_path / "x.html"))
    assert res.returncode == 2 and "is not a folder" in res.stderr


@pytest.mark.slow
def test_play_one_loop_on_a_meshcat_server(scara_run: Path) -> None:
    res = _cli("play", str(scara_run), "--loops", "1", "--speed", "10", "--fps", "10")
    assert res.returncode == 0, res.stderr
    assert re.search(r"meshcat: http://127\.0\.0\.1:\d+/static/", res.stdout)


def test_live_view_paces_the_compiled_run_on_a_meshcat_server() -> None:
    import time

    from voltarm.config import load_config
    from voltarm.experiment import Experiment
    from voltarm.viz import LiveView

    exp = Experiment.build(load_config(CONFIGS / "scara_sim1.yaml", ["duration=1.0"]))
    desired, _, _ = exp.trajectory.evaluate(np.arange(0, exp.ticks, 10) * 1e-3)
    live = LiveView(exp.robot, desired, q0=exp.x0[:3], pace=2.0, fps=15.0)  # a real server
    assert re.match(r"http://127\.0\.0\.1:\d+/static/", live.url)
    start = time.perf_counter()
    res = exp.run(on_tick=live.on_tick, on_tick_every=live.TICK_EVERY)
    wall = time.perf_counter() - start
    assert res.meta["loop"] == "compiled"
    # 1 s of simulated time at twice real time: at least 0.5 s of wall time (the unpaced run
    # takes about 0.02 s), and the frames throttled to 15 per wall second.
    assert wall >= 0.5 - 0.02
    assert 4 <= live.frames_sent <= wall * 15.0 + 1
    with pytest.raises(ValueError, match="pace must be >= 0"):
        LiveView(exp.robot, desired, vis=live.vis, pace=-1.0)


@pytest.mark.slow
def test_run_with_live_view_from_the_command_line(tmp_path: Path) -> None:
    res = _cli(
        "run", str(CONFIGS / "scara_sim1.yaml"), "--set", "duration=0.5", "--live",
        "--live-pace", "5", "--no-figures", "--no-playback", "--quiet", "--out", str(tmp_path),
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert re.search(r"live view: http://127\.0\.0\.1:\d+/static/", res.stdout)
    (folder,) = tmp_path.iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["wall_time_s"] >= 0.5 / 5 - 0.02
