"""A sweep's folder on disk: what its points were run with, and each point's record.

``<out>/<name>/sweep.json`` keeps the identity of the experiment every point shares (a hash of
the base config's bytes, the spec's ``common`` part and the content of every file they name)
and those files' digests; ``points/<id>.json`` is one point's record, written aside and
renamed into place as soon as it finishes. A point's id hashes its values and that identity
(and, for a point whose own values name files, their content), so a point of a changed
experiment is never taken as done: a resume whose base config, ``common`` part or one of their
files changed is refused, naming the files.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from voltarm.analysis.metrics import json_safe
from voltarm.errors import ConfigError, ParameterError
from voltarm.safe_yaml import load_json
from voltarm.studies.identity import PointFiles, changed_files, config_files, files_text
from voltarm.studies.spec import SweepSpec

#: The file that marks a sweep's folder and keeps what its points were run with.
IDENTITY = "sweep.json"
#: The folder of the points' records.
POINTS = "points"


def point_id(point: Mapping[str, Any], identity: str = "") -> str:
    """A stable name for a point: a hash of its sorted key-values and of ``identity`` (the
    hash of the rest of the experiment: the spec's ``common`` and the base config's content,
    :func:`sweep_identity`), so that a point of a changed experiment is never taken as done."""
    text = json.dumps(point, sort_keys=True, default=str) + identity
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def sweep_identity(spec: SweepSpec, config: Path) -> str:
    """A hash of what every point of the sweep ``spec`` shares: the base config file's bytes,
    the spec's ``common`` updates, and the content of every file they name (URDF, meshes, motor
    table: :func:`voltarm.studies.identity.experiment_files`)."""
    digest = hashlib.sha256(config.read_bytes() if config.is_file() else b"")
    digest.update(json.dumps(spec.common, sort_keys=True, default=str).encode())
    digest.update(files_text(config_files(config, spec.common)).encode())
    return digest.hexdigest()[:16]


class PointIds:
    """The id of every point of a sweep (:func:`point_id` of its values, the sweep's identity
    and the files its own values name). A point of a Monte Carlo study with variants hashes its
    variant's updates too, so that a changed variant runs again.

    Args:
        spec: The sweep's spec.
        config: The base config file.
        updates: A point's updates beyond ``common`` (default: the point itself).
    """

    def __init__(
        self,
        spec: SweepSpec,
        config: Path,
        updates: Callable[[Mapping[str, Any]], Mapping[str, Any]] | None = None,
    ) -> None:
        self.identity = sweep_identity(spec, config)
        self._files = PointFiles(config, spec.common)
        self._updates = updates
        self._variants = spec.variants

    def __call__(self, point: Mapping[str, Any]) -> str:
        """The point's id."""
        own = point if self._updates is None else self._updates(point)
        extra = ""
        if self._variants and "variant" in point:
            updates = self._variants.get(str(point["variant"]), {})
            extra = json.dumps(updates, sort_keys=True, default=str)
        return point_id(point, self.identity + self._files(own) + extra)


def check_identity(folder: Path, spec: SweepSpec, identity: str, config: Path) -> None:
    """Refuse to resume a sweep folder whose points come from another experiment (its base
    config, its ``common`` part, or a file they name changed: the points would be stale);
    write the marker of this one.

    Raises:
        ConfigError: Naming what changed, or that the folder's points cannot be checked.
    """
    marker = folder / IDENTITY
    files = config_files(config, spec.common)
    if marker.is_file():
        try:
            facts = load_json(marker.read_bytes(), str(marker), ParameterError)
            old, old_files = facts.get("identity"), facts.get("files")
        except (ValueError, OSError, AttributeError):
            old, old_files = None, None
        if old is not None and old != identity:
            changed = changed_files(old_files, files) if old_files is not None else []
            what = (f"the content of {', '.join(changed)} changed since its points were run"
                    if changed else f"the base config {config.name} or the spec's common part "
                    "(or a file they name) changed")  # fmt: skip
            raise ConfigError(
                f"sweep folder {str(folder)!r} holds a sweep of another experiment ({what}): "
                "give another name or --out, or remove the folder to start again"
            )
    elif (folder / POINTS).is_dir() and any((folder / POINTS).glob("*.json")):
        raise ConfigError(
            f"sweep folder {str(folder)!r} holds points of an older voltarm whose experiment "
            "cannot be checked: give another name or --out, or remove the folder"
        )
    facts = {"identity": identity, "config": str(config), "common": json_safe(spec.common),
             "files": files}  # fmt: skip
    marker.write_text(json.dumps(facts, indent=2, default=str))


def read_points(
    points_dir: Path, warn: Callable[[str], None] | None = None
) -> Iterator[tuple[str, dict[str, Any]]]:
    """``(id, record)`` of every point file, in the order of their names; a file that does not
    parse is named through ``warn`` and set aside as ``.corrupt`` (without ``warn``, skipped)."""
    for path in sorted(points_dir.glob("*.json")):
        try:
            record = load_json(path.read_bytes(), str(path), ParameterError)
            if not isinstance(record, dict):
                raise ValueError("not a mapping")
        except (ValueError, OSError) as exc:
            if warn is not None:
                warn(f"voltarm: warning: point file {path} is corrupt ({exc}); it is run again")
                path.replace(path.with_suffix(".corrupt"))
            continue
        yield path.stem, record


def write_point(points_dir: Path, pid: str, record: Mapping[str, Any]) -> None:
    """A point's record as ``<pid>.json``, strict JSON, written aside and renamed into place."""
    target = points_dir / f"{pid}.json"
    tmp = target.with_suffix(".partial")
    tmp.write_text(json.dumps(json_safe(record), indent=2, default=str, allow_nan=False))
    tmp.replace(target)
