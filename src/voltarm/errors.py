"""The exception hierarchy of voltarm.

Every error that voltarm raises on purpose derives from :class:`VoltarmError`, so a caller (the CLI
among them) can catch the family in one place and print its message without a traceback. Each
message says what was wrong, where, and what would be valid.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any


def _listing(items: Iterable[str], limit: int = 30) -> str:
    items = list(items)
    shown = ", ".join(repr(i) for i in items[:limit])
    if len(items) > limit:
        shown += f", ... ({len(items) - limit} more)"
    return shown


class VoltarmError(Exception):
    """Base class of every error voltarm raises on purpose."""


# --- robot model -----------------------------------------------------------------------------


class RobotModelError(VoltarmError):
    """A robot description cannot be loaded or used."""


class URDFNotFoundError(RobotModelError):
    """The URDF file (or the named robot) does not exist."""

    def __init__(self, path: str, hint: str = "") -> None:
        self.path = path
        msg = f"URDF not found: {path!r}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)


class MalformedURDFError(RobotModelError):
    """The URDF exists but is not a valid robot description."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"malformed URDF {path!r}: {reason}")


class MeshPathError(RobotModelError):
    """A URDF's mesh path leads outside the URDF's folder and its package folders."""

    def __init__(self, path: str, mesh: str, target: str, allowed: Sequence[str]) -> None:
        self.path = path
        self.mesh = mesh
        self.target = target
        super().__init__(
            f"URDF {path!r}: mesh {mesh!r} leads to {target!r}, outside the URDF's folder and its "
            f"package folders ({_listing(allowed, 4)}); a mesh must lie inside one of them: copy "
            "it there, or declare its folder in robot.package_dirs"
        )


class FrameNotFoundError(RobotModelError):
    """A frame name is not in the model; the message lists the valid ones."""

    def __init__(self, name: str, valid: Sequence[str]) -> None:
        self.name = name
        self.valid = list(valid)
        super().__init__(f"frame {name!r} is not in the model; valid frames: {_listing(valid)}")


class JointNotFoundError(RobotModelError):
    """A joint name (to lock, or to configure) is not in the model."""

    def __init__(self, name: str, valid: Sequence[str], purpose: str = "lock") -> None:
        self.name = name
        self.valid = list(valid)
        super().__init__(
            f"cannot {purpose} joint {name!r}: no such joint; valid joints: {_listing(valid)}"
        )


class UnsupportedJointError(RobotModelError):
    """A joint type voltarm does not drive with a motor (e.g. continuous or floating joints)."""


class NoActiveJointError(RobotModelError):
    """A model with no active joint (nv = 0): every joint fixed in the URDF, or locked."""

    def __init__(self, path: str, locked: Sequence[str]) -> None:
        self.path = path
        self.locked = list(locked)
        why = (
            f"every movable joint is locked ({_listing(locked)})"
            if locked
            else "its joints are all fixed"
        )
        super().__init__(
            f"{path!r} leaves no active joint: {why}; voltarm drives an arm's active joints with "
            "motors: leave at least one revolute, continuous or prismatic joint unlocked"
        )


class BackendError(VoltarmError):
    """A plant backend is unknown, or cannot simulate this model (``joint`` names the joint the
    compiled kernels do not cover)."""

    def __init__(self, message: str, joint: str | None = None) -> None:
        self.joint = joint
        super().__init__(message)


class BackendFallbackWarning(RuntimeWarning):
    """``backend="auto"`` took the Pinocchio plant because the compiled kernels do not cover a
    joint (the message, one line, says which)."""


class TaskError(VoltarmError):
    """A task definition that voltarm does not know (its ``field`` is ``"type"`` or
    ``"axes"``; the configuration layer adds the key ``task.<field>``)."""

    def __init__(self, field: str, value: object, hint: str) -> None:
        self.field = field
        self.value = value
        self.hint = hint
        super().__init__(f"task {field} {value!r}: {hint}")


class UnknownRobotError(RobotModelError):
    """A robot name that is not among the example-robot-data arms voltarm knows."""

    def __init__(self, name: str, valid: Sequence[str]) -> None:
        self.name = name
        self.valid = list(valid)
        super().__init__(f"unknown robot {name!r}; available robots: {_listing(valid)}")


class InverseKinematicsError(RobotModelError):
    """Inverse kinematics did not reach the target."""


# --- motors ----------------------------------------------------------------------------------


class MotorParameterError(VoltarmError):
    """A motor table is inconsistent: wrong length, non-positive or non-finite values."""

    def __init__(self, parameter: str, problem: str, valid: str, source: str = "") -> None:
        self.parameter = parameter
        where = f" in {source}" if source else ""
        tail = f"; {valid}" if valid else ""
        super().__init__(f"motor parameter {parameter!r}{where}: {problem}{tail}")


# --- simulation ------------------------------------------------------------------------------


class StateError(VoltarmError):
    """A state vector has the wrong shape or non-finite entries."""


class SimulationError(VoltarmError):
    """A simulation stopped before its end. ``result`` holds what was recorded until then."""

    def __init__(self, message: str, result: Any = None) -> None:
        self.result = result
        super().__init__(message)


class NonFiniteStateError(SimulationError):
    """The plant state became NaN or infinite (the run diverged)."""


class NonFiniteVoltageError(NonFiniteStateError):
    """The controller's commanded voltage became NaN or infinite (its estimate diverged).

    A kind of :class:`NonFiniteStateError`: the controller's state went non-finite, not the
    plant's (which is still the last finite one)."""


class JointLimitError(SimulationError):
    """A joint left its position limits during a run."""


class SingularityError(SimulationError):
    """The arm came too close to a singularity during a run."""


class OverheatingError(SimulationError):
    """A motor's winding passed ``monitor.max_winding_temperature`` during a run."""


class RunInterruptedError(SimulationError):
    """A run was interrupted (Ctrl-C, or SIGTERM); ``result`` holds the ticks it finished."""


class TimingError(VoltarmError):
    """Sampling period, plant step and duration do not fit together."""


# --- configuration ---------------------------------------------------------------------------


class ConfigError(VoltarmError):
    """An experiment configuration is invalid; the message names the key's full path."""


class TrajectoryError(VoltarmError):
    """A desired path is invalid (bad parameters, unreachable, through a singularity)."""


class RunDirectoryError(VoltarmError):
    """A run folder is missing, incomplete, or cannot be written."""


class UnstableLoopError(VoltarmError):
    """The linearised closed loop is predicted unstable and the run was asked to be strict."""


class TuneError(VoltarmError):
    """A tuning cannot go on: e.g. its folder holds the study of a different problem."""


class ParameterError(VoltarmError, ValueError):
    """A library object was given a value out of its range (said in API terms; the config layer
    adds the YAML key). Also a ``ValueError``, as Python's convention for a bad argument."""
