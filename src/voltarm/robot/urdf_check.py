"""Validating a URDF before Pinocchio builds it: XML, structure (yourdfpy), physics, mesh paths.

On every load, from the XML itself: the file parses, its description (:class:`URDFDescription`)
is read, every ``<inertial>`` is physically possible, every mesh path stays inside the URDF's
folder or a package folder (:mod:`voltarm.robot.meshes`). yourdfpy's structural validation runs
once per URDF content; a passed one is kept in a cache that verifies its entries
(:mod:`voltarm.robot.urdf_cache`). What the parsers print (urdfdom's C++ errors, trimesh's and
numpy's warnings) is caught and folded into the one-line error (:mod:`voltarm.capture`).
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from voltarm.capture import library_output, one_line
from voltarm.errors import MalformedURDFError, UnsupportedJointError
from voltarm.robot import meshes, urdf_cache
from voltarm.robot.urdf_description import URDFDescription

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def check_urdf(path: Path, package_dirs: Sequence[Path]) -> URDFDescription:
    """Parse and validate a URDF; return what voltarm needs of its description.

    Raises:
        MalformedURDFError: If the XML does not parse, the description is incomplete or
            invalid, or an ``<inertial>`` is physically impossible.
        MeshPathError: If a mesh path leads outside the URDF's folder and package folders.
    """
    try:
        data = path.read_bytes()
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise MalformedURDFError(str(path), f"XML does not parse: {exc}") from exc
    except OSError as exc:
        raise MalformedURDFError(str(path), f"cannot be read: {exc.strerror or exc}") from exc
    if root.tag != "robot":
        raise MalformedURDFError(str(path), f"the root element is <{root.tag}>, not <robot>")
    if root.get("name") is None:
        raise MalformedURDFError(str(path), '<robot> has no name attribute (<robot name="...">)')
    desc = URDFDescription.from_xml(str(path), root)
    if not desc.robot.links:
        raise MalformedURDFError(str(path), "no <link> in the description")
    check_inertials(str(path), root)
    meshes.check_mesh_paths(path, root, package_dirs)
    if not urdf_cache.verified(data, desc):
        _validate_structure(path, package_dirs)
        urdf_cache.store(data, desc)
    return desc


def _validate_structure(path: Path, package_dirs: Sequence[Path]) -> None:
    """yourdfpy's validation of the URDF's structure (meshes not loaded).

    Raises:
        MalformedURDFError: With yourdfpy's reasons (and what it printed, if anything).
    """

    def handler(fname: str) -> str:
        found = meshes.resolve(fname, path.parent, package_dirs)
        return str(found) if found is not None else fname

    yd_logger = logging.getLogger("yourdfpy")
    previous = yd_logger.level
    yd_logger.setLevel(logging.ERROR)
    desc: Any = None
    reasons = ""
    try:
        with library_output() as said:
            import yourdfpy

            try:
                desc = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                          filename_handler=handler)  # fmt: skip
            except Exception as exc:  # yourdfpy raises assorted types on bad input
                reasons = f"{type(exc).__name__}: {one_line(str(exc))}"
            if desc is not None and not desc.validate():
                reasons = "; ".join(str(e) for e in desc.errors) or "yourdfpy validation failed"
    finally:
        yd_logger.setLevel(previous)
    if reasons:
        extra = said.reason()
        raise MalformedURDFError(str(path), reasons + (f" ({extra})" if extra else ""))
    if desc.robot is None or not desc.robot.links:
        raise MalformedURDFError(str(path), "no <link> in the description")


def _inertial_values(path: str, link: str, inertial: ET.Element) -> tuple[float, np.ndarray]:
    def number(element: ET.Element | None, key: str) -> float:
        text = element.get(key) if element is not None else None
        if text is None:
            return 0.0
        try:
            return float(text)
        except ValueError:
            raise MalformedURDFError(
                path, f"link {link!r} <inertial>: {key} {text!r} is not a number"
            ) from None

    mass = number(inertial.find("mass"), "value")
    m = inertial.find("inertia")
    xx, xy, xz, yy, yz, zz = (number(m, k) for k in _INERTIA_KEYS)
    return mass, np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def check_inertials(path: str, root: ET.Element) -> None:
    """Refuse a physically impossible ``<inertial>``: a negative or non-finite mass, or an
    inertia matrix that is not symmetric positive semi-definite (a zero inertia, a point mass,
    is accepted, and so is rounding noise: an eigenvalue above -1e-6 kg m^2 or -1e-3 of the
    largest).

    Raises:
        MalformedURDFError: Naming the link.
    """
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "")
        mass, inertia = _inertial_values(path, name, inertial)
        if not np.isfinite(mass) or mass < 0:
            raise MalformedURDFError(
                path, f"link {name!r} has mass {mass:g} kg: a mass must be >= 0"
            )
        if not np.all(np.isfinite(inertia)):
            raise MalformedURDFError(path, f"link {name!r} has a non-finite inertia")
        scale = float(np.max(np.abs(inertia)))
        if scale == 0.0:
            continue
        eig = np.linalg.eigvalsh(inertia / scale)  # scaled: no overflow near 1e308
        # tolerance: published URDFs carry rounding noise of ~1e-8 kg m^2 in tiny inertias
        if eig[0] < -max(1e-6 / scale, 1e-3 * float(np.max(np.abs(eig)))):
            shown = ", ".join(f"{e * scale:.3g}" for e in eig.tolist())
            raise MalformedURDFError(
                path,
                f"link {name!r} has an inertia matrix that is not positive semi-definite "
                f"(eigenvalues {shown} kg m^2): every principal moment must be >= 0",
            )


def refuse_active_mimics(desc: URDFDescription, locked: Mapping[str, float]) -> None:
    """Refuse a ``<mimic>`` joint that is not locked: its own motor would drive it freely.

    Raises:
        UnsupportedJointError: Naming the joint, its leader, and the fix.
    """
    for joint in desc.robot.joints:
        mimic = joint.mimic
        if mimic is None or joint.type == "fixed" or joint.name in locked:
            continue  # a fixed joint with a <mimic> tag (Talos' fingers) does not move
        raise UnsupportedJointError(
            f"joint {joint.name!r} mimics joint {mimic.joint!r} (multiplier "
            f"{mimic.multiplier if mimic.multiplier is not None else 1.0:g}, offset "
            f"{mimic.offset if mimic.offset is not None else 0.0:g}); voltarm drives every active "
            f"joint with its own motor and does not model the coupling: lock it "
            f"(locked_joints: {{{joint.name}: value}}) or remove the <mimic>"
        )
