"""What an experiment reads besides its config, by content: the identity of studies.

A resumed sweep or tune may reuse what was computed only for the same experiment, and an
experiment is more than its YAML: the URDF it names (or the one of ``robot.name`` in
example-robot-data), every mesh that URDF names (visual and collision: the plant does not read
them, but the playback, the geometry checks and a user's ``package://`` layout do), and the
motor table file. :func:`experiment_files` hashes each by content, so that an edited motor
table or URDF makes a different identity whatever the paths say.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from voltarm.config.loader import LoadedConfig
from voltarm.config.motors import datasheet_files, motor_file

#: Keys of a config (dotted prefixes) whose values name files the experiment reads.
FILE_KEYS = ("robot", "motors")
MISSING = "missing"


def file_digest(path: Path) -> str:
    """sha256 of a file's bytes, or ``"missing"`` when it cannot be read."""
    digest = hashlib.sha256()
    try:
        with path.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
    except OSError:
        return MISSING
    return digest.hexdigest()


def _mesh_paths(urdf: Path, package_dirs: list[Path]) -> list[Path]:
    """The files the URDF's ``<mesh filename>`` entries resolve to (as the robot loader and the
    playback resolve them: ``package://`` against the package folders, ``file://``, relative to
    the URDF's folder)."""
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError, RecursionError):
        return []
    out: list[Path] = []
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if not name:
            continue
        if name.startswith("package://"):
            rest = name[len("package://") :]
            found = [base / rest for base in package_dirs if (base / rest).is_file()]
            out.append(found[0] if found else Path(name))
            continue
        path = Path(name.removeprefix("file://"))
        out.append(path if path.is_absolute() else urdf.parent / path)
    return out


def _urdf_of(loaded: LoadedConfig) -> tuple[Path | None, list[Path]]:
    """The URDF the config names and the package folders of its meshes."""
    from voltarm.errors import VoltarmError
    from voltarm.robot.sources import example_robot_data_share, example_robot_urdf

    robot = loaded.config.robot
    dirs = [Path(p) for p in robot.package_dirs]
    urdf = Path(robot.urdf) if robot.urdf is not None else None
    if urdf is None and robot.name is not None:
        with contextlib.suppress(VoltarmError):
            urdf = example_robot_urdf(robot.name)[0]
    if urdf is not None:
        dirs.append(urdf.parent)
    with contextlib.suppress(VoltarmError):
        dirs.append(example_robot_data_share())
    return urdf, dirs


def experiment_files(loaded: LoadedConfig) -> dict[str, str]:
    """``{path: sha256}`` of every file the experiment reads: its URDF, the URDF's meshes, the
    motor table file and the catalogue motors' datasheets (a file that cannot be read:
    ``"missing"``)."""
    files: dict[str, str] = {}
    urdf, dirs = _urdf_of(loaded)
    if urdf is not None:
        files[str(urdf)] = file_digest(urdf)
        for mesh in _mesh_paths(urdf, dirs):
            files.setdefault(str(mesh), file_digest(mesh))
    table = motor_file(loaded.config.motors)
    if table is not None:
        files[str(table)] = file_digest(Path(table))
    for sheet in datasheet_files(loaded.config.motors):
        files[str(sheet)] = file_digest(sheet)
    return files


def files_text(files: Mapping[str, str]) -> str:
    """A stable text of :func:`experiment_files` for hashing."""
    return json.dumps(dict(sorted(files.items())))


def changed_files(old: Any, new: Mapping[str, str]) -> list[str]:
    """The names of the files whose content differs between two :func:`experiment_files`."""
    if not isinstance(old, dict):
        return sorted(Path(p).name for p in new)
    keys = set(old) | set(new)
    return sorted(Path(p).name for p in keys if old.get(p) != new.get(p))


def names_files(updates: Mapping[str, Any]) -> bool:
    """Whether a point's updates may change which files the experiment reads."""
    return any(str(key).split(".")[0] in FILE_KEYS for key in updates)


def config_files(config: Path, updates: Mapping[str, Any]) -> dict[str, str]:
    """:func:`experiment_files` of a config file with updates ({} if it does not load: its
    runs fail, and say why)."""
    from voltarm.config import load_config
    from voltarm.errors import VoltarmError

    try:
        return experiment_files(load_config(config, updates=dict(updates)))
    except (VoltarmError, OSError, ValueError, RecursionError):
        return {}


class PointFiles:
    """The extra identity of a sweep point whose own values name files (``robot.urdf``,
    ``motors``, ...): a hash of the content of the files it reads, cached per distinct value;
    ``""`` for a point that names none."""

    def __init__(self, config: Path, common: Mapping[str, Any]) -> None:
        self.config, self.common = config, dict(common)
        self.cache: dict[str, str] = {}

    def __call__(self, point: Mapping[str, Any]) -> str:
        """The point's extra identity."""
        if not names_files(point):
            return ""
        key = json.dumps({k: v for k, v in point.items() if names_files({k: v})},
                         sort_keys=True, default=str)  # fmt: skip
        if key not in self.cache:
            files = config_files(self.config, {**self.common, **point})
            self.cache[key] = hashlib.sha256(files_text(files).encode()).hexdigest()[:16]
        return self.cache[key]
