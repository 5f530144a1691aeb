"""The plant's integration step, chosen from the plant's own fastest modes (``substeps: auto``).

Classic RK4 applied to ``xdot = A x`` multiplies each mode of eigenvalue ``lambda`` by

    R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24,     z = h lambda

per step of length h: it is stable while ``|R(z)| <= 1`` (on the negative real axis up to
``|z| = 2.785``, on the imaginary axis up to 2.828) and accurate while ``|z|`` is well inside that
region. The fastest mode of an electrically driven arm is usually its armature circuit,
``lambda = -R/L``: a 12 V coreless motor with R = 9 ohm and L = 0.3 mH has ``L/R = 33 us``, so four
RK4 steps per millisecond (h = 250 us, ``z = -7.5``) grow by ``|R| = 60`` per step and the state is
non-finite within two ticks whatever the gains. Coulomb friction smoothed over
``FRICTION_EPS`` and light links behind stiff back-EMF coupling give fast modes too.

:func:`choose_step` linearises the plant at the initial state by central differences (the
plant's own ``derivative``, on an electric arm's Pinocchio twin, with every coupling: electrical
and mechanical, friction, gear), takes
the eigenvalues, and with ``substeps: auto`` picks the fewest RK4 steps per sampling period that
put every mode at ``|h lambda| <= ACCURACY``; an explicit ``substeps`` (or ``step``) that is
unstable for the plant is refused before the run, naming the joint whose mode it is, its
``L/R``, and the smallest stable value. :func:`plant_step` is that choice for an electric arm's
run, with the run's size checked (:func:`voltarm.sim.timing.check_plant_steps`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from voltarm.errors import ConfigError
from voltarm.sim.timing import MAX_SUBSTEPS, check_plant_steps

FloatArray = np.ndarray

#: RK4's stability limit on the negative real axis, ``|R(-2.7853)| = 1``.
RK4_REAL_BOUND = 2.785293563405282
#: ``substeps: auto`` keeps every mode at ``|h lambda| <= ACCURACY``: a tenth of a percent of
#: amplitude error per step on a real mode (``|R(-0.5) - e^-0.5| = 2.8e-4``), and well inside
#: the stability region in every direction (its boundary is nowhere closer than 2.5).
ACCURACY = 0.5


def rk4_gain(z: complex | FloatArray) -> FloatArray:
    """``|R(z)|``, the factor by which one RK4 step multiplies a mode with ``z = h lambda``."""
    z = np.asarray(z, dtype=complex)
    return np.asarray(np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24), dtype=float)


def _excess(eigenvalues: FloatArray, h: float) -> FloatArray:
    """How much one RK4 step amplifies each mode beyond what it should: ``|R(z)|`` over
    ``max(1, |e^z|)``. A mode the arm has of its own (a link falling under gravity at rest,
    ``Re lambda > 0``) grows in the exact solution too; RK4 is unstable only where it grows a
    mode faster than that, or at all where the exact solution does not grow."""
    z = h * np.asarray(eigenvalues, dtype=complex)
    return rk4_gain(z) / np.maximum(1.0, np.exp(z.real))


def _stable(eigenvalues: FloatArray, h: float) -> bool:
    return bool(np.all(_excess(eigenvalues, h) <= 1.0 + 1e-9))


def smallest_stable_substeps(eigenvalues: FloatArray, sampling_period: float) -> int:
    """The fewest RK4 steps per period for which every mode is stable (``|R(h lambda)| <= 1``).

    Raises:
        ConfigError: If more than :data:`MAX_SUBSTEPS` would be needed.
    """
    rate = float(np.max(np.abs(eigenvalues), initial=0.0))
    n = max(1, math.floor(sampling_period * rate / 2.9))  # below it no step can be stable
    while not _stable(eigenvalues, sampling_period / n):
        n += 1
        if n > MAX_SUBSTEPS:
            raise ConfigError(
                f"integration.substeps: the plant's fastest mode ({rate:.3g} 1/s) needs more "
                f"than {MAX_SUBSTEPS} RK4 steps per sampling period; check the motor table"
            )
    return n


def accurate_substeps(eigenvalues: FloatArray, sampling_period: float) -> int:
    """The fewest RK4 steps per period that keep every mode at ``|h lambda| <= ACCURACY``."""
    rate = float(np.max(np.abs(eigenvalues), initial=0.0))
    n = max(1, math.ceil(sampling_period * rate / ACCURACY - 1e-9))
    if n > MAX_SUBSTEPS:
        raise ConfigError(
            f"integration.substeps: the plant's fastest mode ({rate:.3g} 1/s) needs {n} RK4 "
            f"steps per sampling period, more than {MAX_SUBSTEPS}; check the motor table"
        )
    return max(n, smallest_stable_substeps(eigenvalues, sampling_period))


@dataclass(frozen=True)
class StepChoice:
    """The plant's integration for a run, and why.

    Attributes:
        substeps: RK4 steps per sampling period. step: Their length h [s].
        auto: Whether ``substeps: auto`` chose it.
        rate: ``|lambda|`` of the plant's fastest mode at the start [1/s].
        joint: The joint whose state dominates that mode. entry: The state entry (``q``,
            ``qd`` or ``I``).
        tau_e: That joint's armature time constant ``L/R`` [s].
        smallest_stable: The fewest substeps for which every mode is stable.
        auto_substeps: What ``substeps: auto`` takes for this plant.
        gain: ``max |R(h lambda)| / max(1, |e^(h lambda)|)`` over the modes at the chosen step
            (<= 1: stable).
    """

    substeps: int
    step: float
    auto: bool
    rate: float
    joint: str
    entry: str
    tau_e: float
    smallest_stable: int
    auto_substeps: int
    gain: float

    @property
    def stable(self) -> bool:
        """Whether every mode of the linearised plant is stable at this step."""
        return self.gain <= 1.0 + 1e-9

    @property
    def z(self) -> float:
        """``h |lambda|`` of the fastest mode."""
        return self.step * self.rate

    def describe(self) -> str:
        """One line: the step, the fastest mode and where it stands against RK4's bounds."""
        how = "substeps: auto" if self.auto else "as configured"
        kind = "armature circuit" if self.entry == "I" else f"{self.entry} mode"
        return (
            f"RK4, {self.substeps} steps per period (h = {1e6 * self.step:.4g} us, {how}); "
            f"fastest plant mode {self.rate:.4g} 1/s ({kind} of {self.joint!r}, L/R = "
            f"{1e6 * self.tau_e:.4g} us): h|lambda| = {self.z:.3g} (stable to "
            f"{RK4_REAL_BOUND:.3g}, auto keeps {ACCURACY}; auto takes {self.auto_substeps}, "
            f"the smallest stable is {self.smallest_stable})"
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "method": "rk4", "substeps": self.substeps, "step_s": self.step, "auto": self.auto,
            "fastest_mode_per_s": self.rate, "fastest_mode_joint": self.joint,
            "fastest_mode_state": self.entry, "tau_e_s": self.tau_e,
            "h_lambda": self.z, "smallest_stable_substeps": self.smallest_stable,
            "auto_substeps": self.auto_substeps,
        }  # fmt: skip


def plant_eigenvalues(plant: Any, x0: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Eigenvalues and eigenvectors of the plant's Jacobian ``d xdot / d x`` at ``x0`` (central
    differences of ``plant.derivative``; the derivative is affine in the voltage, so none is
    applied). The LuGre bristles' own decay ``d(dz/dt)/dz`` is left out: the plant advances
    the bristles exactly over a step (:mod:`voltarm.actuators.lugre`), so it does not bound the
    step; their coupling to the shafts (spring and damper) is kept."""
    x0 = np.asarray(x0, dtype=float)
    size = x0.shape[0]
    n = int(getattr(plant, "n", size // 3))  # 3 n, and n more per block after I
    zero = np.zeros(n)
    A = np.empty((size, size))
    for j in range(size):
        h = 1e-6 * max(1.0, abs(x0[j]))
        dx = np.zeros(size)
        dx[j] = h
        A[:, j] = (
            plant.derivative(x0 + dx, zero, zero) - plant.derivative(x0 - dx, zero, zero)
        ) / (2 * h)
    blocks = tuple(getattr(plant, "state_blocks", ()))
    if "z" in blocks:
        start = blocks.index("z") * n
        for k in range(start, start + n):
            A[k, k] = 0.0
    values, vectors = np.linalg.eig(A)
    return values, vectors


def choose_step(
    plant: Any,
    x0: FloatArray,
    sampling_period: float,
    substeps: int | None,
    joint_names: tuple[str, ...] | list[str],
    tau_e: FloatArray,
) -> StepChoice:
    """The RK4 substeps for a run: ``substeps`` checked against the plant, or (None) chosen.

    Args:
        plant: The plant (anything with ``derivative(x, v, phi)``; without it, only the
            armature rates ``R/L`` are used). An electric arm is linearised on its Pinocchio
            twin (:meth:`~voltarm.plants.ElectricArm.reference`, which the compiled plant
            follows to 1e-11): its 2 m derivatives from Python then need no compiled kernel,
            so that a first run compiles the plant's rows beside the closed loop, not before
            it (:mod:`voltarm.compile_ahead`).
        x0: The initial state (``[q, qd, I]`` and the blocks after it, ``state_blocks``).
        sampling_period: T [s].
        substeps: The configured number of steps per period, or None for ``auto``.
        joint_names: The joints, in state order.
        tau_e: Each motor's ``L/R`` [s].

    Returns:
        The choice.

    Raises:
        ConfigError: If ``substeps`` is unstable for the plant: names the joint, its ``L/R``,
            and the smallest stable value.
    """
    tau_e = np.asarray(tau_e, dtype=float)
    n = tau_e.shape[0]
    values: FloatArray = -1.0 / tau_e
    owner = np.arange(2 * n, 3 * n)  # the armature modes belong to the currents
    reference = getattr(plant, "reference", None)
    if callable(reference):  # an electric arm: its Pinocchio twin, no compiled kernel
        plant = reference()
    if hasattr(plant, "derivative"):
        eig, vec = plant_eigenvalues(plant, x0)
        if np.all(np.isfinite(eig)):
            values = np.concatenate([values, eig])
            owner = np.concatenate([owner, np.argmax(np.abs(vec), axis=0)])
    fastest = int(np.argmax(np.abs(values)))
    rate = float(abs(values[fastest]))
    entry_index = int(owner[fastest])
    joint = int(entry_index % n)
    entry = tuple(getattr(plant, "state_blocks", ("q", "qd", "I", "T")))[entry_index // n]
    T = float(sampling_period)
    stable_min = smallest_stable_substeps(values, T)
    auto_n = accurate_substeps(values, T)
    stages = getattr(plant, "lugre_stage_rates", None)
    if stages is not None and stages(x0, T) is not None:  # LuGre: what its stages see
        stable_min = _lugre_substeps(stages, x0, T, stable_min, RK4_REAL_BOUND)
        auto_n = _lugre_substeps(stages, x0, T, max(auto_n, stable_min), ACCURACY)
    chosen = auto_n if substeps is None else int(substeps)
    gain = float(np.max(_excess(values, T / chosen)))
    choice = StepChoice(chosen, T / chosen, substeps is None, rate, str(joint_names[joint]),
                        entry, float(tau_e[joint]), stable_min, auto_n, gain)  # fmt: skip
    if stages is not None and chosen < stable_min and choice.stable:
        raise ConfigError(
            f"integration.substeps: {chosen} RK4 steps per sampling period (h = "
            f"{1e6 * choice.step:.4g} us) cannot hold the sticking shafts under this plant's "
            f"LuGre friction: their stages see the damping (damping + stiffness h / 2) through "
            f"the joint inertia at {max(stages(x0, choice.step)) * choice.step:.3g} / h, past "
            f"RK4's stability bound ({RK4_REAL_BOUND:.3g} / h); the smallest stable value is "
            f"substeps: {stable_min} (substeps: auto takes {auto_n})"
        )
    if not choice.stable:
        raise ConfigError(
            f"integration.substeps: {chosen} RK4 steps per sampling period (h = "
            f"{1e6 * choice.step:.4g} us) are unstable for this plant: joint {choice.joint!r} "
            f"has L/R = {1e6 * choice.tau_e:.4g} us, and its fastest mode ({rate:.4g} 1/s) puts "
            f"h|lambda| at {choice.z:.3g}, beyond RK4's stability bound ({RK4_REAL_BOUND:.3g}), "
            f"so the state would turn non-finite within a few ticks; the smallest stable value is "
            f"substeps: {stable_min} (substeps: auto takes {auto_n})"
        )
    return choice


def _lugre_substeps(stages: Any, x0: FloatArray, T: float, n: int, bound: float) -> int:
    """The fewest substeps from n up at which every LuGre stage rate (an ``ElectricArm``'s
    ``lugre_stage_rates``) times h is within ``bound``.

    A step holds the sticking shafts while h times their fastest stage rate (the damping their
    RK4 stages see, ``damping + stiffness h / 2``, through the joint inertia) is within RK4's
    real bound: a real mode RK4 integrates. Measured (``bench/lugre_stage_bound.py``, the SCARA
    at 60 random settings): every step at or below 2.698 brought the nudged arm to rest with
    the bristles carrying gravity exactly, every one at 2.905 or above did not (a false rest or
    a limit cycle, never a non-finite state); docs/model.md, "LuGre friction".

    Raises:
        ConfigError: If more than :data:`MAX_SUBSTEPS` would be needed.
    """
    n = max(1, int(n))
    while float(np.max(stages(x0, T / n))) * T / n > bound:
        n += 1
        if n > MAX_SUBSTEPS:
            raise ConfigError(
                f"integration.substeps: the LuGre friction's stiffness and damping need more "
                f"than {MAX_SUBSTEPS} RK4 steps per sampling period; check motors.lugre"
            )
    return n


def plant_step(
    arm: Any, x0: FloatArray, sampling_period: float, requested: int | None, ticks: int
) -> StepChoice:
    """The RK4 step of an electric arm's run: :func:`choose_step` with the arm's armature time
    constants, for ``requested`` substeps (:func:`voltarm.sim.timing.requested_substeps`; None:
    ``auto``) over ``ticks`` ticks.

    Raises:
        ConfigError: If the configured step is unstable for the plant.
        TimingError: If the run would take more than
            :data:`~voltarm.sim.timing.MAX_PLANT_STEPS` RK4 steps.
    """
    electric = arm.electric
    tau_e = np.asarray(electric.inductance) / np.asarray(electric.resistance)
    step = choose_step(arm, x0, sampling_period, requested, electric.joint_names, tau_e)
    hint = "" if requested is not None else " (substeps: auto chose them for the motors)"
    check_plant_steps(ticks, step.substeps, hint)
    return step
