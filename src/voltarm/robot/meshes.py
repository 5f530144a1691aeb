"""Where a URDF's mesh files may come from: inside its own folder or a declared package folder.

A mesh file is read by voltarm (into ``playback.html``, base64) and copied (into a run folder's
``robot/meshes/``), so a URDF that names ``/etc/passwd``, ``../../secret.stl`` or
``package://../../..`` would copy or embed a file of the user's that the URDF's author chose.
Every mesh path is therefore resolved as Pinocchio does (``package://PKG/REST`` against each
package folder in turn, ``file://`` and plain paths against the URDF's folder) and then, with
every symbolic link followed, must lie inside one of the *roots*: the URDF's folder and the
package folders declared for it (``robot.package_dirs``; example-robot-data's ``share`` folder
is always one). A path that resolves anywhere else is refused (:class:`MeshPathError`).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from pathlib import Path

from voltarm.errors import MeshPathError

PACKAGE = "package://"
FILE = "file://"


def roots(urdf_dir: Path, package_dirs: Iterable[Path]) -> tuple[Path, ...]:
    """The folders meshes may lie in, with their links resolved: the URDF's, then the packages'."""
    out: list[Path] = []
    for folder in (urdf_dir, *package_dirs):
        real = Path(os.path.realpath(folder))
        if real not in out:
            out.append(real)
    return tuple(out)


def resolve(filename: str, urdf_dir: Path, package_dirs: Sequence[Path]) -> Path | None:
    """The file a mesh path names, as Pinocchio looks it up (None: a package file found in no
    package folder). ``package://`` paths are tried in each package folder in turn."""
    if filename.startswith(PACKAGE):
        rest = filename[len(PACKAGE) :]
        for base in package_dirs:
            candidate = Path(base) / rest
            if candidate.exists():
                return candidate
        return None
    path = Path(filename.removeprefix(FILE))
    return path if path.is_absolute() else urdf_dir / path


def inside(path: Path, allowed: Sequence[Path]) -> bool:
    """Whether ``path``, its links followed, lies inside one of ``allowed`` (resolved roots)."""
    real = Path(os.path.realpath(path))
    return any(real == root or real.is_relative_to(root) for root in allowed)


def confine(
    filename: str, urdf: Path, package_dirs: Sequence[Path], what: str = "mesh"
) -> Path | None:
    """The file a mesh path names, refused unless it lies inside the URDF's folder or a
    package folder (None: a ``package://`` file found in no package folder).

    Raises:
        MeshPathError: Naming the mesh path, where it leads and the folders allowed.
    """
    path = resolve(filename, urdf.parent, package_dirs)
    if path is None:
        return None
    allowed = roots(urdf.parent, package_dirs)
    if not inside(path, allowed):
        raise MeshPathError(str(urdf), filename, os.path.realpath(path), [str(r) for r in allowed])
    return path


def check_mesh_paths(urdf: Path, root: ET.Element, package_dirs: Sequence[Path]) -> None:
    """Refuse a URDF any of whose ``<mesh filename>`` leads outside its folder and its package
    folders (:func:`confine`); a mesh that does not exist is left to the geometry loader.

    Raises:
        MeshPathError: For the first mesh path that leads outside.
    """
    for mesh in root.iter("mesh"):
        name = mesh.get("filename") or ""
        if name:
            confine(name, urdf, package_dirs)
