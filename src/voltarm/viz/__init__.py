"""Meshcat playback: the scene of a run, a self-contained HTML export, a server, a live view.

Nothing in the model, plant or controller imports this package.
"""

from voltarm.viz.playback import ExportInfo, LiveView, export_html, play, resample, start_server
from voltarm.viz.scene import RobotVisual, VisualPart, robot_visual

__all__ = [
    "ExportInfo",
    "LiveView",
    "RobotVisual",
    "VisualPart",
    "export_html",
    "play",
    "resample",
    "robot_visual",
    "start_server",
]
