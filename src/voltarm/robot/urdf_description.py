"""What voltarm reads of a URDF beyond Pinocchio's model: joints (type, child, ``<mimic>``) and
links (whether they have an ``<inertial>``), read from the XML itself."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from typing import Any

from voltarm.errors import MalformedURDFError


@dataclass(frozen=True)
class URDFMimic:
    """A joint's ``<mimic>``: leader joint, multiplier, offset (None where the URDF omits it)."""

    joint: str
    multiplier: float | None
    offset: float | None


@dataclass(frozen=True)
class URDFJoint:
    """What voltarm reads of a URDF ``<joint>`` beyond Pinocchio's model."""

    name: str
    type: str
    child: str
    mimic: URDFMimic | None


@dataclass(frozen=True)
class URDFLink:
    """A URDF ``<link>``: its name and whether it has an ``<inertial>`` (None if not)."""

    name: str
    inertial: bool | None


@dataclass(frozen=True)
class URDFSummary:
    """The ``<robot>`` of a URDF: its joints and links."""

    joints: tuple[URDFJoint, ...]
    links: tuple[URDFLink, ...]


def _number(path: str, where: str, text: str | None) -> float | None:
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        raise MalformedURDFError(path, f"{where}: {text!r} is not a number") from None


@dataclass(frozen=True)
class URDFDescription:
    """The joints and links of a URDF (``.robot.joints``, ``.robot.links``), as read from its
    XML (:meth:`from_xml`): the ``<joint>`` and ``<link>`` children of ``<robot>``."""

    robot: URDFSummary

    @classmethod
    def from_xml(cls, path: str, root: ET.Element) -> URDFDescription:
        """Read the description from the URDF's parsed ``<robot>`` element.

        Raises:
            MalformedURDFError: If a joint has no ``<child link>``, or a mimic a non-number.
        """
        joints = []
        for j in root.findall("joint"):
            name = j.get("name", "")
            child = j.find("child")
            if child is None or not child.get("link"):
                raise MalformedURDFError(path, f"joint {name!r} has no <child link=...>")
            m = j.find("mimic")
            mimic = None
            if m is not None:
                where = f"joint {name!r} <mimic>"
                mimic = URDFMimic(m.get("joint", ""),
                                  _number(path, where, m.get("multiplier")),
                                  _number(path, where, m.get("offset")))  # fmt: skip
            joints.append(URDFJoint(name, j.get("type", ""), child.get("link", ""), mimic))
        links = tuple(
            URDFLink(lk.get("name", ""), None if lk.find("inertial") is None else True)
            for lk in root.findall("link")
        )
        return cls(URDFSummary(tuple(joints), links))

    def as_dict(self) -> dict[str, Any]:
        """The description as plain JSON data."""
        return asdict(self)
