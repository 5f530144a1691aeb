"""Playback of a recorded run: a self-contained HTML file, a meshcat server, a live view.

The same scene-building code feeds a meshcat server (``meshcat.Visualizer``) or a recording
window that only collects the commands; the HTML export packs those commands with meshcat's own
viewer script into one file that plays in a browser with no server.
"""

from __future__ import annotations

import base64
import contextlib
import io
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import meshcat.animation as manim
import numpy as np
import umsgpack

from voltarm.errors import RunDirectoryError
from voltarm.robot import Robot
from voltarm.sim import SimResult
from voltarm.viz import page
from voltarm.viz.scene import (
    ACTUAL_COLOR,
    ROOT,
    RobotVisual,
    View,
    draw_paths,
    draw_robot,
    frame_view,
    line,
    robot_visual,
    set_link_poses,
)

FloatArray = np.ndarray


@dataclass(frozen=True)
class Frames:
    """A run resampled at a display frame rate.

    Attributes:
        times: Simulated time of each frame [s], ``0, 1/fps, ...`` up to the run's end.
        q: Joint positions at each frame.
        x_desired: Desired task point at each frame [m].
        x_actual: Actual task point at each frame [m].
    """

    times: FloatArray
    q: FloatArray
    x_desired: FloatArray
    x_actual: FloatArray


#: The most frames a playback has (10 min at 30 frames/s): a higher rate is lowered to fit.
MAX_FRAMES = 18_000


def playback_fps(result: SimResult, fps: float) -> float:
    """The frame rate a playback uses: ``fps``, but no more than one frame per recorded row
    and no more than :data:`MAX_FRAMES` frames in all.

    Raises:
        RunDirectoryError: If ``fps`` is not a finite number > 0.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise RunDirectoryError(f"fps must be a finite number > 0, got {fps}")
    end = max(len(result), 1) * result.record_period
    return float(min(fps, 1.0 / result.record_period, (MAX_FRAMES - 1) / end))


def resample(result: SimResult, fps: float) -> Frames:
    """Frames at ``fps`` from a result: the tick nearest below each frame time (zero-order hold);
    the frame at the run's very end uses the final state.

    Raises:
        RunDirectoryError: If the result is empty.
    """
    n_ticks = len(result)
    if n_ticks == 0:
        raise RunDirectoryError("the run recorded no tick; there is nothing to play")
    T = result.record_period
    end = n_ticks * T
    fps = playback_fps(result, fps)
    n_frames = int(np.floor(end * fps + 1e-9)) + 1
    times = np.arange(n_frames) / fps
    idx = np.minimum(np.floor(times / T + 1e-9).astype(int), n_ticks - 1)
    n = result["q"].shape[1]
    q = result["q"][idx].copy()
    at_end = times >= end - 1e-12
    q[at_end] = result.final_state[:n]
    x_actual = result["X"][idx].copy() if "X" in result else result["X_d"][idx].copy()
    return Frames(times, q, result["X_d"][idx].copy(), x_actual)


class RecordingWindow:
    """A stand-in for meshcat's ``ViewerWindow`` that keeps the packed commands in order."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command: Any) -> None:
        """Pack one meshcat command as the server would forward it to a browser."""
        self.commands.append(umsgpack.packb(command.lower()))


def recording_visualizer() -> tuple[meshcat.Visualizer, RecordingWindow]:
    """A meshcat visualizer that records instead of talking to a server."""
    window = RecordingWindow()
    return meshcat.Visualizer(window=window), window


def build_scene(vis: Any, visual: RobotVisual, frames: Frames) -> View:
    """Robot at the first frame, desired path, target marker and camera."""
    poses = visual.link_poses(frames.q[0])
    draw_robot(vis, visual, poses)
    draw_paths(vis, frames.x_desired)
    return frame_view(vis, np.vstack([frames.x_desired, [p[:3, 3] for p in poses]]))


def build_animation(
    vis: Any,
    visual: RobotVisual,
    frames: Frames,
    fps: float,
    speed: float = 1.0,
    trace_piece: float = 0.1,
) -> manim.Animation:
    """The meshcat animation of a run: one clip per moving link, the target marker, and the
    actual path in pieces of ``trace_piece`` seconds that appear as time passes.

    Args:
        speed: Playback speed relative to simulated time.
    """
    clip_fps = fps * speed  # frame f plays at f / (fps * speed) seconds
    anim = manim.Animation(default_framerate=clip_fps)
    robot_node = vis[f"{ROOT}/robot"]
    moving = [
        (i, link) for i, (link, m) in enumerate(zip(visual.links, visual.moving, strict=True)) if m
    ]
    for f, q in enumerate(frames.q):
        poses = visual.link_poses(q)
        for i, link in moving:
            anim.at_frame(robot_node[link], f).set_transform(poses[i])
        marker = np.eye(4)
        marker[:3, 3] = frames.x_desired[f]
        anim.at_frame(vis[f"{ROOT}/path/target"], f).set_transform(marker)
    last = len(frames.times) - 1
    per_piece = max(1, round(trace_piece * fps))
    for k, start in enumerate(range(0, last, per_piece)):
        stop = min(start + per_piece, last)
        node = vis[f"{ROOT}/path/actual/{k:04d}"]
        node.set_object(line(frames.x_actual[start : stop + 1], ACTUAL_COLOR, 3.0))
        frame_vis = anim.at_frame(node, 0)
        frame_vis.set_property("visible", "boolean", start == 0)
        if start > 0:
            anim.at_frame(node, start).set_property("visible", "boolean", True)
        anim.at_frame(node, last).set_property("visible", "boolean", True)
    return anim


@dataclass(frozen=True)
class ExportInfo:
    """What an HTML export wrote.

    Attributes:
        path: The file.
        size_bytes: Its size.
        frames: Animation frames (``floor(duration * fps) + 1``).
        link_tracks: Moving links, one animated clip each.
        view: How the scene is framed (camera and shift).
    """

    path: Path
    size_bytes: int
    frames: int
    link_tracks: int
    view: View
    note: str = ""


def export_html(
    result: SimResult,
    robot: Robot,
    path: str | Path,
    fps: float = 30.0,
    speed: float = 1.0,
    geometry: str = "visual",
    title: str | None = None,
) -> ExportInfo:
    """Write a self-contained HTML file that plays the run in any browser, with no server.

    Args:
        result: The run.
        robot: The arm the run simulated (its URDF gives the drawing).
        path: Output file.
        fps: Animation frames per simulated second.
        speed: Playback speed relative to simulated time.
        geometry: ``"visual"`` or ``"collision"`` meshes (collision meshes are lighter).
        title: Page title (default: the experiment's name).
    """
    asked = fps
    fps = playback_fps(result, fps) if len(result) else fps
    note = (
        ""
        if fps == asked
        else f"{asked:g} frames/s lowered to {fps:.4g} (the recorded rate, and "
        f"{MAX_FRAMES} frames at most)"
    )
    frames = resample(result, fps)
    visual = robot_visual(robot, geometry)
    vis, window = recording_visualizer()
    view = build_scene(vis, visual, frames)
    anim = build_animation(vis, visual, frames, fps, speed)
    vis.set_animation(anim, play=True, repetitions=np.iinfo(np.int32).max)
    name = title or str(result.meta.get("experiment") or robot.name)
    duration = float(frames.times[-1])
    caption = (
        f"voltarm · {name} · {robot.name} · {duration:g} s at {speed:g}x · "
        "black: desired path, red: actual tool path"
    )
    info = {"name": name, "fps": fps, "speed": speed, "frames": len(frames.times)}
    html = page.render(
        f"voltarm: {name}", caption, info,
        [base64.b64encode(c).decode("ascii") for c in window.commands],
    )  # fmt: skip
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(html, encoding="utf-8")
    tmp.replace(path)
    return ExportInfo(
        path, path.stat().st_size, len(frames.times), len(visual.moving_links), view, note
    )


# --- meshcat server ---------------------------------------------------------------------------


def start_server(host: str = "127.0.0.1") -> meshcat.Visualizer:
    """Start a meshcat server (a child process whose page listens on ``host`` only, see
    :mod:`voltarm.viz.server`) and return a visualizer connected to it.

    Raises:
        ConfigError: If ``host`` is not an address voltarm listens on
            (:func:`voltarm.listen.check_host`).
    """
    from voltarm.viz.server import Server

    server = Server(host)
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL; we print ours
        vis = meshcat.Visualizer(zmq_url=server.zmq_url)
    vis.window.server_proc = server.proc
    vis.window.web_url = server.web_url
    return vis


def play(
    result: SimResult,
    robot: Robot,
    vis: meshcat.Visualizer,
    speed: float = 1.0,
    fps: float = 30.0,
    loops: int = 0,
    geometry: str = "visual",
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> int:
    """Play a run on a meshcat server at ``speed`` times real time, ``loops`` times (0: until
    interrupted). Returns the number of frames sent."""
    fps = playback_fps(result, fps)
    frames = resample(result, fps)
    visual = robot_visual(robot, geometry)
    vis[ROOT].delete()
    build_scene(vis, visual, frames)
    sent = 0
    loop = 0
    while loops == 0 or loop < loops:
        start = clock()
        trace: list[FloatArray] = []
        for f, q in enumerate(frames.q):
            due = start + frames.times[f] / speed
            wait = due - clock()
            if wait > 0:
                sleep(wait)
            set_link_poses(vis, visual, visual.link_poses(q))
            marker = np.eye(4)
            marker[:3, 3] = frames.x_desired[f]
            vis[f"{ROOT}/path/target"].set_transform(marker)
            trace.append(frames.x_actual[f])
            if len(trace) > 1:
                vis[f"{ROOT}/path/actual/live"].set_object(line(np.array(trace), ACTUAL_COLOR, 3.0))
            sent += 1
        loop += 1
    return sent


class LiveView:
    """Streams a running simulation to a meshcat server: use :meth:`on_tick` as the loop's
    tick callback (every few ticks is enough, see :data:`TICK_EVERY`).

    The compiled loop runs Simulation 1 about 50 times faster than real time, too fast to
    watch, so the view paces the simulation: with ``pace`` = 1 (the default) the simulated
    time advances no faster than the wall clock (2: twice as fast; 0: no pacing). A frame
    (link poses and the target marker) is sent only when at least ``1 / fps`` wall seconds have
    passed since the last one; the actual-path trace is re-sent every ``trace_every`` frames.
    Frames are sent from the simulation's own thread: meshcat's request-reply socket makes a
    sender thread fight the simulation for the interpreter lock, which costs more than it
    saves (measured: fewer frames and a slower run).
    """

    #: Ticks between callbacks that the CLI asks for (10 ms of simulated time at T = 1 ms).
    TICK_EVERY = 10

    def __init__(
        self,
        robot: Robot,
        desired: FloatArray,
        vis: meshcat.Visualizer | None = None,
        fps: float = 15.0,
        geometry: str = "visual",
        q0: FloatArray | None = None,
        trace_every: int = 5,
        pace: float = 1.0,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not pace >= 0:
            raise ValueError(f"pace must be >= 0 (simulated seconds per wall second), got {pace}")
        self.vis = vis if vis is not None else start_server()
        self.visual = robot_visual(robot, geometry)
        self.period = 1.0 / fps
        self.trace_every = int(trace_every)
        self.pace = float(pace)
        self.frames_sent = 0
        self._clock, self._sleep = clock, sleep
        self._last = -np.inf
        self._origin: float | None = None  # wall time at which the simulated time was 0
        self._trace: list[FloatArray] = []
        self._tool = robot.frame_id
        self.vis[ROOT].delete()
        poses = self.visual.link_poses(robot.neutral() if q0 is None else q0)
        draw_robot(self.vis, self.visual, poses)
        draw_paths(self.vis, desired)
        frame_view(self.vis, np.vstack([desired, [p[:3, 3] for p in poses]]))

    @property
    def url(self) -> str:
        """Address of the meshcat page."""
        return str(self.vis.url())

    def on_tick(self, k: int, t: float, q: FloatArray, x_desired: FloatArray) -> None:
        """Wait until the wall clock catches up with ``t / pace``, then send a frame if one is
        due (see the class docstring)."""
        now = self._clock()
        if self.pace > 0:
            if self._origin is None:
                self._origin = now - t / self.pace
            ahead = self._origin + t / self.pace - now
            if ahead > 0:
                self._sleep(ahead)
                now = self._clock()
        if now - self._last < self.period:
            return
        self._last = now
        set_link_poses(self.vis, self.visual, self.visual.link_poses(q))
        marker = np.eye(4)
        marker[:3, 3] = x_desired
        self.vis[f"{ROOT}/path/target"].set_transform(marker)
        self._trace.append(np.array(self.visual.data.oMf[self._tool].translation))
        if len(self._trace) > 1 and self.frames_sent % self.trace_every == 0:
            self.vis[f"{ROOT}/path/actual/live"].set_object(
                line(np.array(self._trace), ACTUAL_COLOR, 3.0)
            )
        self.frames_sent += 1
