"""The meshcat scene of a run: the robot from its URDF visual geometry, the desired path, the
actual tool path, a marker at the desired point.

Scene tree (under meshcat's root ``/meshcat``)::

    voltarm/robot/<link>                  rigid pose of a link (animated for moving links)
    voltarm/robot/<link>/<geometry>       the geometry's fixed placement in the link
    voltarm/robot/<link>/<geometry>/shape the drawn object, with its scale (mesh scale, or the
                                          cylinder's turn from z to meshcat's y axis)
    voltarm/path/desired                  the desired path (a line)
    voltarm/path/actual/<k>               the actual tool path, in pieces shown as time passes
    voltarm/path/target                   a marker at the current desired point

Meshcat animations store only position and quaternion; keeping every scale on the static
``shape`` node below the animated link pose means non-uniformly scaled meshes stay right.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from voltarm.robot import Robot

FloatArray = np.ndarray
ROOT = "voltarm"


@dataclass(frozen=True)
class VisualPart:
    """One visual geometry of the robot, in the frame of the link that carries it.

    Attributes:
        link: Name of the link frame in the robot model.
        name: Geometry name (unique).
        kind: ``box``, ``cylinder``, ``sphere`` or ``mesh``.
        dims: Box (x, y, z) lengths; cylinder (radius, length); sphere (radius,) [m].
        mesh_path: Mesh file (``mesh`` only).
        scale: Mesh scale per axis.
        rgba: Colour, each in [0, 1].
        placement: 4 x 4 pose of the geometry in the link frame.
    """

    link: str
    name: str
    kind: str
    dims: tuple[float, ...]
    mesh_path: str
    scale: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    placement: FloatArray


@dataclass(frozen=True)
class RobotVisual:
    """The robot's visual parts grouped by link, and how to pose the links.

    It keeps its own Pinocchio data, so posing the links never disturbs the robot's (a live
    view may pose them from another thread).

    Attributes:
        parts: Every drawable part.
        links: Link frames that carry parts, in model order.
        frame_ids: Their frame ids in the robot model.
        moving: Whether each link moves with the joints (parent joint is not the universe).
        model: The robot's Pinocchio model.
        data: Pinocchio data of this visual's own.
    """

    parts: tuple[VisualPart, ...]
    links: tuple[str, ...]
    frame_ids: tuple[int, ...]
    moving: tuple[bool, ...]
    model: pin.Model
    data: pin.Data

    @property
    def moving_links(self) -> list[str]:
        """Names of the links that move."""
        return [name for name, m in zip(self.links, self.moving, strict=True) if m]

    def link_poses(self, q: FloatArray) -> list[FloatArray]:
        """World poses (4 x 4) of :attr:`links` at configuration ``q``."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return [np.array(self.data.oMf[i].homogeneous) for i in self.frame_ids]


def drawable_geometry(robot: Robot, geometry: str = "visual") -> tuple[str, str | None]:
    """The geometry to draw for the one asked, and a note when it is not the one asked: a URDF
    without ``<collision>`` tags is drawn with its visual geometry.

    Raises:
        RobotModelError: If the URDF has neither visual nor collision geometry.
    """
    from voltarm.errors import RobotModelError

    if len(robot.geometry(geometry).geometryObjects) > 0:
        return geometry, None
    other = "visual" if geometry == "collision" else "collision"
    if len(robot.geometry(other).geometryObjects) == 0:
        raise RobotModelError(
            f"{str(robot.urdf_path)!r} has no <visual> or <collision> geometry to draw"
        )
    return other, f"{str(robot.urdf_path)!r} has no <{geometry}> geometry: drawing its <{other}>"


def robot_visual(robot: Robot, geometry: str = "visual") -> RobotVisual:
    """Collect the robot's visual parts from Pinocchio's geometry model of its URDF.

    Args:
        robot: The arm.
        geometry: ``"visual"`` (default) or ``"collision"`` meshes (lighter files); without
            that kind of tag in the URDF, the other (:func:`drawable_geometry`).
    """
    geometry, _ = drawable_geometry(robot, geometry)
    geom = robot.geometry(geometry)
    model = robot.model
    parts: list[VisualPart] = []
    links: list[str] = []
    frame_ids: list[int] = []
    moving: list[bool] = []
    for obj in geom.geometryObjects:
        frame = model.frames[obj.parentFrame]
        link = frame.name
        local = frame.placement.actInv(obj.placement).homogeneous
        shape = obj.geometry
        kind_name = type(shape).__name__
        mesh_path = ""
        if kind_name == "Box":
            kind, dims = "box", tuple(float(2 * h) for h in shape.halfSide)
        elif kind_name == "Cylinder" or kind_name == "Capsule":
            kind, dims = "cylinder", (float(shape.radius), float(2 * shape.halfLength))
        elif kind_name == "Sphere":
            kind, dims = "sphere", (float(shape.radius),)
        elif obj.meshPath and Path(obj.meshPath).suffix.lower() in (".dae", ".stl", ".obj"):
            kind, dims, mesh_path = "mesh", (), str(obj.meshPath)
        else:
            continue  # a shape meshcat cannot draw from a file (e.g. a convex hull only)
        rgba = tuple(float(c) for c in obj.meshColor)
        parts.append(
            VisualPart(
                link=link,
                name=obj.name,
                kind=kind,
                dims=dims,
                mesh_path=mesh_path,
                scale=(float(obj.meshScale[0]), float(obj.meshScale[1]), float(obj.meshScale[2])),
                rgba=(rgba[0], rgba[1], rgba[2], rgba[3]),
                placement=np.array(local),
            )
        )
        if link not in links:
            links.append(link)
            frame_ids.append(int(obj.parentFrame))
            moving.append(int(frame.parentJoint) != 0)
    return RobotVisual(
        tuple(parts), tuple(links), tuple(frame_ids), tuple(moving), model, model.createData()
    )


# --- meshcat objects ------------------------------------------------------------------------


def _color(rgba: tuple[float, ...]) -> int:
    r, g, b = (round(255 * min(max(c, 0.0), 1.0)) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _material(rgba: tuple[float, ...]) -> mg.Material:
    opacity = float(rgba[3]) if len(rgba) > 3 else 1.0
    return mg.MeshLambertMaterial(color=_color(rgba), opacity=opacity, transparent=opacity < 1.0)


def _load_mesh(path: str) -> mg.Geometry:
    suffix = Path(path).suffix.lower()
    if suffix == ".dae":
        return mg.DaeMeshGeometry.from_file(path)
    if suffix == ".stl":
        return mg.StlMeshGeometry.from_file(path)
    return mg.ObjMeshGeometry.from_file(path)


def _shape(part: VisualPart) -> tuple[mg.Geometry, FloatArray]:
    """The meshcat geometry of a part and the static transform of its ``shape`` node."""
    tf = np.eye(4)
    if part.kind == "box":
        return mg.Box(list(part.dims)), tf
    if part.kind == "cylinder":
        # meshcat (three.js) cylinders run along y; URDF cylinders along z.
        tf[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        return mg.Cylinder(height=part.dims[1], radius=part.dims[0]), tf
    if part.kind == "sphere":
        return mg.Sphere(part.dims[0]), tf
    tf[:3, :3] = np.diag(part.scale)
    return _load_mesh(part.mesh_path), tf


def draw_robot(vis: Any, visual: RobotVisual, poses: list[FloatArray]) -> None:
    """Put every part of the robot into the scene, links at ``poses``."""
    robot_node = vis[f"{ROOT}/robot"]
    for link, pose in zip(visual.links, poses, strict=True):
        robot_node[link].set_transform(pose)
    for part in visual.parts:
        node = robot_node[part.link][part.name]
        node.set_transform(part.placement)
        geometry, shape_tf = _shape(part)
        node["shape"].set_object(geometry, _material(part.rgba))
        node["shape"].set_transform(shape_tf)


def set_link_poses(vis: Any, visual: RobotVisual, poses: list[FloatArray]) -> None:
    """Move the moving links (one ``set_transform`` each)."""
    robot_node = vis[f"{ROOT}/robot"]
    for link, pose, moving in zip(visual.links, poses, visual.moving, strict=True):
        if moving:
            robot_node[link].set_transform(pose)


def line(points: FloatArray, color: int, width: float = 2.0) -> mg.Line:
    """A polyline through ``points`` (N, 3)."""
    geometry = mg.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    return mg.Line(geometry, mg.LineBasicMaterial(color=color, linewidth=width))


DESIRED_COLOR = 0x222222
ACTUAL_COLOR = 0xD62728
TARGET_COLOR = 0x2CA02C


def draw_paths(vis: Any, desired: FloatArray) -> None:
    """The desired path and the marker of the desired point."""
    vis[f"{ROOT}/path/desired"].set_object(line(desired, DESIRED_COLOR, 2.0))
    vis[f"{ROOT}/path/target"].set_object(
        mg.Sphere(0.012), mg.MeshLambertMaterial(color=TARGET_COLOR)
    )
    pose = np.eye(4)
    pose[:3, 3] = desired[0]
    vis[f"{ROOT}/path/target"].set_transform(pose)


@dataclass(frozen=True)
class View:
    """How the scene is framed.

    Attributes:
        shift: Translation applied to the whole voltarm scene [m].
        eye: Camera position in the world [m]; meshcat's camera looks at the world origin with
            z up, vertical field of view 75 degrees.
    """

    shift: FloatArray
    eye: FloatArray


def choose_view(points: FloatArray, azimuth_deg: float = -55.0) -> View:
    """The view of the region that holds ``points`` (N, 3) [m]: the scene shifted so that the
    region's center sits at meshcat's orbit center (the world origin), and the camera above and
    to the side, far enough to see it all."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.25)
    az, el = np.radians(azimuth_deg), np.radians(30.0)
    eye = 2.0 * radius * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    return View(shift=-center, eye=eye)


def frame_view(vis: Any, points: FloatArray) -> View:
    """Apply :func:`choose_view` to the scene and meshcat's default camera."""
    view = choose_view(points)
    shift = np.eye(4)
    shift[:3, 3] = view.shift
    vis[ROOT].set_transform(shift)
    # meshcat's grid and axes mark its origin, which the shift has moved off the robot's base
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    # meshcat's camera lives in a y-up frame turned +90 degrees about x: (x, y, z) -> (x, z, -y)
    eye = view.eye
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0]), float(eye[2]), float(-eye[1])]
    )
    return view
