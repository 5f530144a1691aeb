"""A bank of geared permanent-magnet DC motors, one per active joint (paper eqs. 2-5).

Per joint i (all diagonal in the paper's matrix form):

    J thm_dd + B thm_d + r tau = Km I          motor shaft (eq. 2, 5)
    r thm_d = qd                               gear (eq. 3)
    R I + L dI/dt + Kb r^-1 qd + phi = v       armature circuit (eqs. 4, 8)

The amplifier saturates the commanded voltage at ``±v_max`` (:mod:`voltarm.kernels.amplifier`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from voltarm.actuators.cogging import Cogging
from voltarm.actuators.limits import DriveLimits
from voltarm.actuators.lugre import LuGre
from voltarm.actuators.thermal import Thermal
from voltarm.errors import ConfigError, MotorParameterError
from voltarm.safe_yaml import load_yaml
from voltarm.validation import read_text

FloatArray = np.ndarray

#: The reference motor of docs/scara.md (the gear ratio r is chosen per joint by
#: :meth:`MotorBank.for_effort_limits`).
REFERENCE_MOTOR: dict[str, float] = {
    "R": 1.6,
    "L": 4.8e-3,
    "Kb": 0.26,
    "Km": 0.26,
    "J": 2.0e-4,
    "B": 1.0e-3,
    "r": 0.01,
    "v_max": 40.0,
}

#: Parameter symbol -> (description, unit).
PARAMETERS: dict[str, tuple[str, str]] = {
    "R": ("armature resistance", "ohm"),
    "L": ("armature inductance", "H"),
    "Kb": ("back-EMF constant", "V s/rad"),
    "Km": ("torque constant", "N m/A"),
    "J": ("rotor inertia", "kg m^2"),
    "B": ("rotor viscous damping", "N m s/rad"),
    "r": ("gear ratio joint/motor (m/rad for prismatic)", "-"),
    "v_max": ("amplifier voltage limit", "V"),
}


#: The range of every motor parameter, in SI units. No DC motor comes near its ends (a
#: nano-ohm winding, a gigahenry coil, a 10^9:1 gear), and within it the coefficients the plant
#: integrates (``Km/r``, ``Kb/r``, ``B/r^2``, ``J/r^2``, ``R/L``) stay below 1e27, so that
#: the plant's derivative and the matrix exponential of the check before every run are finite
#: (``L = 1e-50`` or ``Kb = 1e50`` made the check raise before every run).
PARAMETER_RANGE = (1e-9, 1e9)


def _readonly(
    values: Any, name: str, n: int, joint_names: Sequence[str], source: str
) -> FloatArray:
    if isinstance(values, Mapping):
        unknown = [k for k in values if k not in joint_names]
        missing = [j for j in joint_names if j not in values]
        if unknown or missing:
            problem = f"no joint {unknown[0]!r}" if unknown else f"no value for {missing[0]!r}"
            raise MotorParameterError(
                name,
                problem,
                f"a mapping needs exactly the joints {', '.join(joint_names)}",
                source,
            )
        values = [values[j] for j in joint_names]
    items = values if isinstance(values, list | tuple | np.ndarray) else [values]
    for item in items:
        # a YAML boolean is not a number (``R: true`` was taken as 1 ohm); a string may be
        # one (YAML 1.1 reads ``1e-3`` as a string), which np.array converts below
        if isinstance(item, bool | np.bool_) or not isinstance(item, int | float | str | np.number):
            raise MotorParameterError(
                name, f"{item!r} is not a number", "give numbers, one per joint or one", source
            )
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise MotorParameterError(
            name, f"{values!r} is not a number", "give numbers", source
        ) from exc
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise MotorParameterError(
            name,
            f"{arr.size} values for {n} active joints",
            f"give one value per joint ({', '.join(joint_names)}) or a single scalar",
            source,
        )
    low, high = PARAMETER_RANGE
    for i, value in enumerate(arr):
        if not np.isfinite(value) or value <= 0.0:
            raise MotorParameterError(
                name,
                f"value {value} for joint {joint_names[i]!r} is not positive and finite",
                f"{PARAMETERS[name][0]} must be > 0 [{PARAMETERS[name][1]}]",
                source,
            )
        if not low <= value <= high:
            raise MotorParameterError(
                name,
                f"value {value:g} for joint {joint_names[i]!r} is out of range",
                f"{PARAMETERS[name][0]} must be from {low:g} to {high:g} "
                f"[{PARAMETERS[name][1]}] (the plant's coefficients, ratios of up to three "
                "parameters, must stay far inside float64)",
                source,
            )
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class MotorBank:
    """Parameters of one geared PMDC motor per active joint, as read-only arrays of length n.

    Attributes:
        R: Armature resistance [ohm].
        L: Armature inductance [H].
        Kb: Back-EMF constant [V s/rad].
        Km: Torque constant [N m/A].
        J: Rotor inertia [kg m^2].
        B: Rotor viscous damping [N m s/rad].
        r: Gear ratio, joint over motor [-] (r = 0.01 is 100:1; m/rad for a prismatic joint).
        v_max: Amplifier voltage limit [V].
        joint_names: The joints the motors drive, in order.
        thermal: The windings' heating (:class:`~voltarm.actuators.thermal.Thermal`), or None:
            the resistance stays ``R``.
        limits: The drive's torque, current and current-rate limits
            (:class:`~voltarm.actuators.limits.DriveLimits`), or None: the voltage limit only.
        cogging: The motors' cogging torque (:class:`~voltarm.actuators.cogging.Cogging`), or
            None.
        lugre: LuGre friction at the motor shafts (:class:`~voltarm.actuators.lugre.LuGre`),
            or None.
    """

    R: FloatArray
    L: FloatArray
    Kb: FloatArray
    Km: FloatArray
    J: FloatArray
    B: FloatArray
    r: FloatArray
    v_max: FloatArray
    joint_names: tuple[str, ...] = field(default=())
    thermal: Thermal | None = None
    limits: DriveLimits | None = None
    cogging: Cogging | None = None
    lugre: LuGre | None = None

    @classmethod
    def create(
        cls,
        n: int | None = None,
        joint_names: Sequence[str] | None = None,
        source: str = "",
        **params: float | Sequence[float] | Mapping[str, float],
    ) -> MotorBank:
        """Build and validate a bank from keyword arguments; a scalar applies to every joint.

        Args:
            n: Number of motors (defaults to ``len(joint_names)``).
            joint_names: Joint names for messages and tables.
            source: Where the values come from (a file), for messages.
            **params: ``R, L, Kb, Km, J, B, r, v_max`` (all required), each a scalar, one
                value per joint, or a mapping of every joint name to its value.

        Returns:
            The validated bank.

        Raises:
            MotorParameterError: A parameter is missing, unknown, of the wrong length, or not
                positive and finite.
        """
        if n is None:
            if joint_names is None:
                raise MotorParameterError("n", "unknown number of motors", "give n or joint_names")
            n = len(joint_names)
        names = tuple(joint_names) if joint_names is not None else tuple(f"j{i}" for i in range(n))
        if len(names) != n:
            raise MotorParameterError(
                "joint_names", f"{len(names)} names for {n} motors", "", source
            )
        unknown = sorted(set(params) - set(PARAMETERS))
        if unknown:
            raise MotorParameterError(
                unknown[0],
                "unknown parameter",
                f"valid parameters: {', '.join(PARAMETERS)}",
                source,
            )
        missing = [p for p in PARAMETERS if p not in params]
        if missing:
            raise MotorParameterError(
                missing[0], "missing", f"every motor table needs {', '.join(PARAMETERS)}", source
            )
        arrays = {p: _readonly(params[p], p, n, names, source) for p in PARAMETERS}
        return cls(**arrays, joint_names=names)  # type: ignore[arg-type]

    @classmethod
    def from_mapping(
        cls, table: Mapping[str, Any], joint_names: Sequence[str], source: str = "motor table"
    ) -> MotorBank:
        """Build a bank from a mapping such as a parsed ``motors.yaml``.

        Raises:
            MotorParameterError: As :meth:`create`; the message names the source.
        """
        for key in table:
            if not isinstance(key, str):
                raise MotorParameterError(
                    str(key),
                    f"{key!r} is not a parameter name",
                    f"the keys of a motor table are the names {', '.join(PARAMETERS)}",
                    source,
                )
        return cls.create(joint_names=joint_names, source=source, **dict(table))

    @classmethod
    def from_yaml(cls, path: str | Path, joint_names: Sequence[str]) -> MotorBank:
        """Load a motor table from a YAML file (keys ``R, L, Kb, Km, J, B, r, v_max``).

        Raises:
            ConfigError: If the file is missing or is not a mapping.
            MotorParameterError: If a parameter is invalid.
        """
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"motor table not found: {str(path)!r}")
        table = load_yaml(read_text(path, "motor table"), f"motor table {str(path)!r}")
        if not isinstance(table, dict):
            raise ConfigError(f"motor table {str(path)!r} must be a mapping of R, L, Kb, ...")
        return cls.from_mapping(table, joint_names, source=str(path))

    @classmethod
    def for_effort_limits(
        cls,
        joint_names: Sequence[str],
        efforts: Sequence[float],
        reference: Mapping[str, float] | None = None,
    ) -> MotorBank:
        """The documented default for an arm without a motor table: the reference motor of
        docs/scara.md on every joint, with the gear ratio chosen so that the stall torque at the
        amplifier limit, ``Km v_max / (R r)``, equals the joint's effort limit in the URDF.

        For the SCARA (650 N m) this gives r = 0.01, its own table.

        Raises:
            MotorParameterError: If an effort limit is not positive (the URDF gives none), or
                so large or small that the gear sized from it is outside the range of a gear
                ratio (an effort of 1e308 N m made r about 1e-308: a singular loop model).
        """
        ref: dict[str, Any] = dict(REFERENCE_MOTOR if reference is None else reference)
        stall = ref["Km"] * ref["v_max"] / ref["R"]
        low, high = PARAMETER_RANGE
        for name, effort in zip(joint_names, efforts, strict=True):
            if not effort > 0:
                raise MotorParameterError(
                    "r",
                    f"joint {name!r} has no effort limit in the URDF to size its gear from",
                    "give a motor table (motors: in the experiment)",
                )
            if not low <= stall / float(effort) <= high:
                raise MotorParameterError(
                    "r",
                    f"joint {name!r} has an effort limit of {float(effort):g} in the URDF: the "
                    f"default motor's gear sized from it would be r = {stall / float(effort):.3g}",
                    f"an effort limit from {stall / high:.3g} to {stall / low:.3g} gives a gear "
                    f"ratio from {low:g} to {high:g}; give the URDF's true effort limit or a "
                    "motor table (motors: in the experiment)",
                    "default motors",
                )
        ref["r"] = [stall / float(e) for e in efforts]
        return cls.create(joint_names=joint_names, source="default motors", **ref)

    # --- derived quantities -----------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of motors."""
        return int(self.R.shape[0])

    @property
    def reflected_inertia(self) -> FloatArray:
        """Rotor inertia seen at the joint, ``J / r^2`` [kg m^2 or kg]."""
        return self.J / self.r**2

    def table(self) -> str:
        """A plain-text table of the parameters, one row per joint."""
        head = f"{'joint':<14}" + "".join(f"{p:>12}" for p in PARAMETERS)
        units = f"{'':<14}" + "".join(f"{'[' + PARAMETERS[p][1] + ']':>12}" for p in PARAMETERS)
        rows = [head, units]
        for i, name in enumerate(self.joint_names):
            vals = "".join(f"{getattr(self, p)[i]:>12.4g}" for p in PARAMETERS)
            rows.append(f"{name:<14}{vals}")
        return "\n".join(rows)
