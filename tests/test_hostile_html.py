"""Playback pages built from hostile names run none of their script (issue 18, item 1).

The names come from files people share: a URDF's ``<robot name>`` and link names, the
experiment's name in a run's metadata, the run folder's name. Each hostile name below holds
markup that, if it reached the page as markup, would run a script leaving a mark: the page title
``PWNED`` or a ``data-xss`` attribute on ``<body>``, both built at run time (``'PW'+'NED'``) so
that the escaped text of the name itself never contains them. The pages are opened in real
headless Chromium; the DOM it dumps after the scripts ran must hold neither mark, must show each
name as text, and the screenshot must still show the arm.
"""

from __future__ import annotations

import html
import json
import subprocess
import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pytest

import browser
from conftest import CONFIGS, SCARA_URDF
from voltarm import Robot
from voltarm.sim import SimResult
from voltarm.viz import export_html
from voltarm.viz.page import script_json

MARK = "document.body.setAttribute('data-x'+'ss','{}')"
ROBOT_NAME = (
    "</div><script>document.title='PW'+'NED'</script>"
    f'<img src=x onerror="{MARK.format("robot")}"><div>'
)
LINK_NAME = f'<img src=x onerror="{MARK.format("link")}">'
EXPERIMENT = (
    "</script><script>document.title='PW'+'NED'</script><!--\u2028\u2029"
    f'</title><svg onload="{MARK.format("experiment")}"></svg>'
)
RED = (230, 51, 51)  # the test arm's box (0.9, 0.2, 0.2)
ORANGE = (242, 115, 13)  # the SCARA's link1


def _assert_no_script_ran(dom: str, *names: str) -> None:
    assert "<html" in dom
    assert "PWNED" not in dom, "a hostile script set the title"
    assert "data-xss" not in dom, "a hostile script marked the body"
    for name in names:  # shown as text: Chromium serialises text with &lt; &gt; &amp;
        shown = html.escape(name.split("\u2028")[0], quote=False)
        assert shown in dom, f"{name[:30]!r} is not shown as text"


def _drawn(page: Path, rgb: tuple[int, int, int]) -> int:
    img = browser.screenshot(page, 1500, fragment="t=0").astype(int)
    return int((np.abs(img - np.array(rgb)).max(axis=2) < 40).sum())


def _hostile_arm(folder: Path) -> Path:
    link = quoteattr(LINK_NAME)
    (folder / "arm.urdf").write_text(
        f"""<robot name={quoteattr(ROBOT_NAME)}>
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link={link}/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <link name={link}>
    <inertial><origin xyz="0.2 0 0"/><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.1 0.05"/></geometry>
      <material name="m"><color rgba="0.9 0.2 0.2 1"/></material></visual>
  </link>
  <joint name="tip" type="fixed"><parent link={link}/><child link="tool"/>
    <origin xyz="0.4 0 0"/></joint>
  <link name="tool"/>
</robot>"""
    )
    return folder / "arm.urdf"


def test_script_json_is_json_with_no_markup() -> None:
    value = {"name": EXPERIMENT + "&amp;<!--]]>", "n": [1, 2.5]}
    encoded = script_json(value)
    assert json.loads(encoded) == value
    for raw in ("<", ">", "&", "\u2028", "\u2029"):
        assert raw not in encoded


@pytest.mark.slow
def test_hostile_robot_link_and_experiment_names_run_no_script(tmp_path: Path) -> None:
    robot = Robot.from_urdf(_hostile_arm(tmp_path), "tool")
    assert robot.name == ROBOT_NAME
    t = np.arange(100) * 0.01
    q = (0.8 * np.sin(t))[:, None]
    x = np.array([robot.task_position(qi) for qi in q])
    result = SimResult(
        t, {"q": q, "X": x, "X_d": x}, np.concatenate([q[-1], [0.0, 0.0]]),
        {"sampling_period": 0.01, "experiment": EXPERIMENT},
    )  # fmt: skip
    page = tmp_path / "hostile.html"
    export_html(result, robot, page, fps=10)
    dom = browser.dump_dom(page, 1500)
    _assert_no_script_ran(dom, ROBOT_NAME, EXPERIMENT, LINK_NAME)
    assert "<canvas" in dom  # meshcat's viewer ran
    assert _drawn(page, RED) > 300, "the arm is not drawn"


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "voltarm.cli", *args], capture_output=True,
                          text=True, timeout=300)  # fmt: skip


def _set_experiment(npz: Path, name: str) -> None:
    """Rewrite the experiment's name in a run's ``results.npz`` metadata."""
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    meta["experiment"] = name
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(npz, **arrays)


@pytest.mark.slow
def test_run_and_export_of_hostile_names_run_no_script(tmp_path: Path) -> None:
    urdf = tmp_path / "scara.urdf"
    urdf.write_text(
        SCARA_URDF.read_text().replace(
            '<robot name="scara">', f"<robot name={quoteattr(ROBOT_NAME)}>"
        )
    )
    out = tmp_path / "runs"
    res = _cli("run", str(CONFIGS / "scara_sim1.yaml"), "--out", str(out), "--quiet",
               "--no-figures", "--set", "duration=0.5", "--set", f"robot.urdf={urdf}")  # fmt: skip
    assert res.returncode == 0, res.stderr
    (folder,) = out.iterdir()
    dom = browser.dump_dom(folder / "playback.html", 1500)
    _assert_no_script_ran(dom, ROBOT_NAME)
    assert "<canvas" in dom

    # a run folder shared with a crafted name and a crafted experiment name in its metadata
    crafted = folder.with_name("run<img src=x onerror=\"document.title='PW'+'NED'\">")
    folder.rename(crafted)
    _set_experiment(crafted / "results.npz", EXPERIMENT)
    page = tmp_path / "shared.html"
    res = _cli("export", str(crafted), "--html", str(page))
    assert res.returncode == 0, res.stderr
    dom = browser.dump_dom(page, 1500)
    _assert_no_script_ran(dom, ROBOT_NAME, EXPERIMENT)
    assert _drawn(page, ORANGE) > 200
