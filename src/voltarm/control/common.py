"""What every task-space controller shares: the task, the inverse of its Jacobian
(:func:`choose_inverse`, the one rule of ``inverse: auto``), the compiled task measurement into a
record (:func:`measure_into`), the standard telemetry ``X, e, ed, edd, sigma_min``, and
:class:`TaskController`, whose Python ``step`` and compiled tick run the controller's one
compiled law; for joints the kernels do not know it measures the task with Pinocchio instead
(:class:`TaskErrors`) and hands the measurement to the same law."""

from __future__ import annotations

from abc import abstractmethod
from typing import Any, Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, PositiveFloat

from voltarm.actuators import MotorBank
from voltarm.control.base import Controller, ControllerParams
from voltarm.errors import ConfigError
from voltarm.kernels.dispatch import tick_once
from voltarm.kernels.loop import ControllerKernel
from voltarm.kernels.models import kernel_tree, task_kernel
from voltarm.kernels.task import TaskLaw, damped_apply, measure_task, smallest_singular_value
from voltarm.kernels.tree import Tree
from voltarm.robot import Robot, Task
from voltarm.validation import StrictModel

FloatArray = np.ndarray


def choose_inverse(inverse: str, m: int, n: int, damping: float) -> Literal["exact", "dls"]:
    """The inverse of the task Jacobian a law uses: ``auto`` is the exact inverse for a square
    Jacobian without damping, else the damped least squares (``dls``).

    Args:
        inverse: ``"auto"``, ``"exact"`` or ``"dls"``.
        m, n: Task coordinates and joints.
        damping: lambda of the damped least squares [m/rad].

    Raises:
        ConfigError: For ``exact`` with a Jacobian that is not square.
    """
    if inverse == "auto":
        return "exact" if m == n and damping == 0.0 else "dls"
    if inverse == "exact" and m != n:
        raise ConfigError(
            f"controller.inverse: 'exact' needs a square Jacobian ({m} task, {n} joints); "
            "use inverse: dls (or auto)"
        )
    if inverse not in ("exact", "dls"):
        raise ConfigError(f"controller.inverse: {inverse!r}; valid: auto, exact, dls")
    return "exact" if inverse == "exact" else "dls"


#: ``controller.voltage_scale``: a number, a diagonal, an n x n matrix, or ``model``.
VoltageScale = PositiveFloat | list[PositiveFloat] | list[list[float]] | Literal["model"]


class NullSpace(StrictModel):
    """A posture term for redundant arms, acting only in the null space of ``Jh``.

    The term is ``Sigma (I - Jh^+ Jh) (gain (q_posture - q) - damping qd)``, with ``Sigma``
    the controller's voltage scale (1 V s^2/rad in the paper's law, where ``gain`` is in V/rad).

    Attributes:
        gain: ``k_null`` [1/s^2 times the voltage scale; V/rad with the paper's scale of 1]
            (0 switches it off).
        damping: ``d_null`` [1/s times the voltage scale] (0: none, as in the paper's law).
        posture: Joint positions to return to; default the initial configuration.
    """

    gain: float = Field(default=0.0, ge=0.0)
    damping: float = Field(default=0.0, ge=0.0)
    posture: list[float] | None = None


class Posture(NamedTuple):
    """The null-space posture's memory: ``pending[0]`` 1.0 while the posture is still to take
    from the measured q (its first tick), and the posture ``q_null`` (n,) [rad or m]."""

    pending: np.ndarray
    q_null: np.ndarray


def posture_state(n: int, posture: list[float] | None) -> Posture:
    """A :class:`Posture` reset for a run: pending unless ``posture`` is given.

    Raises:
        ConfigError: If ``posture`` does not have n values.
    """
    if posture is not None and len(posture) != n:
        raise ConfigError(f"controller.null_space.posture: {len(posture)} values for {n} joints")
    state = Posture(np.ones(1), np.zeros(n))
    reset_posture(state, posture)
    return state


def reset_posture(state: Posture, posture: list[float] | None) -> None:
    """Forget the posture taken at the last run's first tick (keep one the config gives)."""
    state.pending[0] = 1.0 if posture is None else 0.0
    state.q_null[:] = 0.0 if posture is None else np.asarray(posture, dtype=float)


@njit(cache=True, error_model="numpy", inline="always")
def null_space_into(
    x: np.ndarray, Jh: np.ndarray, k_null: float, d_null: float, damping: float, st: Posture,
    out: np.ndarray,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """``out += (I - Jh^+ Jh) (k_null (q_null - q) - d_null qd)`` at the measured
    ``x = [q, qd, ...]`` (the damped least-squares ``Jh^+``); the first call takes the posture
    from q when it is pending."""
    n = Jh.shape[1]
    if st.pending[0] > 0.5:
        for i in range(n):  # a loop: a slice copy compiles numba's shape error
            st.q_null[i] = x[i]
        st.pending[0] = 0.0
    P = damped_apply(Jh, Jh, damping)
    for i in range(n):
        acc = 0.0
        for c in range(n):
            nk = (1.0 if i == c else 0.0) - P[i, c]
            acc += nk * k_null * (st.q_null[c] - x[c]) - nk * d_null * x[n + c]
        out[i] += acc


@njit(cache=True, error_model="numpy", inline="always")
def scale_into(
    vscale: np.ndarray, unit: bool, u: np.ndarray, out: np.ndarray, k: int
) -> None:  # pragma: no cover - compiled
    """Row k of ``out`` = ``Sigma u`` (``u`` itself when ``unit``: the identity, to the bit)."""
    n = u.shape[0]
    for i in range(n):
        if unit:
            out[k, i] = u[i]
        else:
            acc = 0.0
            for c in range(n):
                acc += vscale[i, c] * u[c]
            out[k, i] = acc


def scale_matrix(value: Any, robot: Robot, motors: MotorBank, q_ref: FloatArray) -> FloatArray:
    """A baseline's ``voltage_scale`` as an n x n matrix (``model`` at ``q_ref``; an
    experiment resolves it at the initial configuration before)."""
    from voltarm.control.design.voltage_scale import voltage_scale_matrix

    return voltage_scale_matrix(value, robot, motors, q_ref)


class TaskState(NamedTuple):
    """The task measurement's memory: ``flags[0]`` 1.0 while the first tick is pending, the
    previous task velocity ``v_prev`` (m,)."""

    flags: np.ndarray
    v_prev: np.ndarray


class TaskLog(NamedTuple):
    """A baseline's record (N rows): ``v_cmd`` (N, n), ``X`` (N, 3), ``e, ed, edd`` (N, m),
    ``sigma_min`` (N,), and the law's own signal ``extra`` (N, n): ``s`` of the sliding mode,
    ``q_d`` of the joint PID (unused, (N, 0), by task PD)."""

    v_cmd: np.ndarray
    X: np.ndarray
    e: np.ndarray
    ed: np.ndarray
    edd: np.ndarray
    sigma_min: np.ndarray
    extra: np.ndarray


# Inlined into each tick (numba IR) rather than compiled once per record type: each record
# type (the baselines', the paper's controller's) would compile it apart, about 1 s each.
@njit(cache=True, error_model="numpy", inline="always")
def measure_into(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    law: TaskLaw, st: TaskState, log: Any,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip  # pragma: no cover - compiled
    """The shared start of a task-space tick: the task measurement
    (:func:`voltarm.kernels.task.measure_task`) into row k of the record's ``X, e, ed, edd,
    sigma_min`` (any record with those fields).

    Returns ``(J, A, X)``: the task Jacobian (m, n), the measured task acceleration (m,) and
    the tool position."""
    n = tree.parent.shape[0]
    m = log.e.shape[1]
    J = np.empty((m, n))
    A = np.empty(m)
    first = st.flags[0] > 0.5
    pf = measure_task(k, x, X_d, V_d, A_d, tree, law.task, st.v_prev, first, J, log.e[k],
                      log.ed[k], log.edd[k], A)  # fmt: skip
    st.flags[0] = 0.0
    for a in range(3):
        log.X[k, a] = pf[a]
    log.sigma_min[k] = smallest_singular_value(J)
    return J, A, pf


class TaskErrors:
    """``e, ed, edd`` of a task at each tick, with ``A_k = (V_k - V_{k-1}) / T`` (0 at k = 0)."""

    def __init__(self, task: Task, sampling_period: float) -> None:
        self.task = task
        self.T = float(sampling_period)
        self.reset()

    def reset(self) -> None:
        """Forget the previous task velocity."""
        self._v_prev: FloatArray | None = None

    def __call__(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, a_d: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(X, J, e, ed, edd, A)``: tool position, task Jacobian, errors, and the measured task
        acceleration."""
        X, R, J = self.task.kinematics(q)
        V = J @ qd
        A = np.zeros_like(V) if self._v_prev is None else (V - self._v_prev) / self.T
        self._v_prev = V
        e, ed, edd = self.task.errors(X, R, V, A, x_d, v_d, a_d)
        return X, J, e, ed, edd, A


class TaskController(Controller):
    """Base of the task-space controllers: the task, the record and its telemetry, and the
    law's compiled tick (registered with :func:`voltarm.kernels.dispatch.register_tick`).

    A subclass implements :meth:`_kernel` (the law's parameters and state for the kernels). A
    baseline names its own signal in :attr:`extra` (one value per joint); a controller with
    other signals gives their shapes (:meth:`_record_shapes`) and its record's tuple
    (:meth:`_log`). For joints the kernels do not know (or ``compiled=False``), a subclass
    implements :meth:`_measured_law`, which runs the same compiled law on a measurement made
    with Pinocchio; without it the controller needs the compiled kinematics.
    """

    #: The telemetry name of a baseline's own signal (the record's ``extra``), or None.
    extra: str | None = None

    def __init__(
        self, robot: Robot, motors: MotorBank, sampling_period: float, params: ControllerParams,
        task: Task | None = None, compiled: bool = True,
    ) -> None:  # fmt: skip
        super().__init__(robot, motors, sampling_period)
        self.params = params
        self.task = task if task is not None else Task(robot)
        self.errors = TaskErrors(self.task, sampling_period)
        n, m = robot.nv, self.task.m
        self.n, self.m = n, m
        self._task_kernel = task_kernel(self.task, sampling_period)
        self._task_state = TaskState(np.ones(1), np.zeros(m))
        self._kernel_params, self._kernel_state = self._kernel()
        #: The kinematics of the compiled tick (None: measured with Pinocchio, for joints the
        #: kernels do not know, or ``compiled=False``).
        self._tree: Tree | None = kernel_tree(robot) if compiled and self._has_tick() else None
        if self._tree is None and type(self)._measured_law is TaskController._measured_law:
            raise ConfigError(
                f"controller.type {self.name}: the law runs on the compiled kinematics only, "
                f"which do not cover this arm's joints ({', '.join(robot.joint_names)})"
            )
        rows = {name: np.zeros((1, *shape)) for name, shape in self._record_shapes().items()}
        self._log1 = self._log(rows)
        self.telemetry = {
            name: arr.reshape(arr.shape[1:]) for name, arr in rows.items() if name != "v_cmd"
        }
        self._x1 = np.zeros(2 * n)
        self._path1 = np.zeros((3, 1, 3))
        self.reset()

    @property
    def compiled(self) -> bool:
        """Whether the whole tick (kinematics too) runs in the compiled kernel; else the
        kinematics come from Pinocchio and the law is the same compiled code."""
        return self._tree is not None

    def _has_tick(self) -> bool:
        """Whether the law has a compiled tick for this task (default: any task)."""
        return True

    @abstractmethod
    def _kernel(self) -> tuple[Any, Any]:
        """The compiled law's ``(params, state)``."""

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> None:  # fmt: skip
        """The compiled law on a Pinocchio measurement (errors in row 0 of the one-row
        record), writing ``v_cmd`` (and the law's signals) into row 0. None by default: the
        controller then needs the compiled kinematics."""
        raise NotImplementedError

    def _record_shapes(self) -> dict[str, tuple[int, ...]]:
        """The shape of one tick of each array of the record, ``v_cmd`` first, by its name."""
        n, m = self.n, self.m
        shapes: dict[str, tuple[int, ...]] = {
            "v_cmd": (n,), "X": (3,), "e": (m,), "ed": (m,), "edd": (m,), "sigma_min": (),
        }  # fmt: skip
        if self.extra:
            shapes[self.extra] = (n,)
        return shapes

    def _log(self, arrays: dict[str, FloatArray]) -> Any:
        """The kernel's record from the record's arrays (N rows each), by name."""
        N = arrays["v_cmd"].shape[0]
        extra = arrays[self.extra] if self.extra else np.zeros((N, 0))
        return TaskLog(arrays["v_cmd"], arrays["X"], arrays["e"], arrays["ed"], arrays["edd"],
                       arrays["sigma_min"], extra)  # fmt: skip

    def _law(self) -> TaskLaw:
        """The task and inverse of the compiled law (``jacobian_scale``, ``damping`` and
        ``inverse`` of the parameters, :func:`choose_inverse`)."""
        p: Any = self.params
        damping = float(p.damping)
        inverse = choose_inverse(getattr(p, "inverse", "auto"), self.m, self.n, damping)
        return TaskLaw(self._task_kernel, float(getattr(p, "jacobian_scale", 1.0)),
                       inverse == "exact", damping)  # fmt: skip

    def reset(self) -> None:
        """Forget the previous task velocity."""
        self.errors.reset()
        self._task_state.flags[0] = 1.0
        self._task_state.v_prev[:] = 0.0
        self._task_kernel.R_desired[:] = self.task.R_desired

    def compiled_tick(self, record: dict[str, np.ndarray]) -> ControllerKernel | None:
        """The compiled tick, writing into the run's record (``v_cmd`` and the telemetry)."""
        if self._tree is None:
            return None
        return ControllerKernel(self._tree, self._kernel_params, self._kernel_state,
                                self._log(record), None)  # fmt: skip

    def _python_tick(self, x: FloatArray, path: FloatArray) -> None:
        """The compiled tick at row 0 of the one-row record."""
        fn: Any = tick_once
        fn(x, path, self._tree, self._kernel_params, self._kernel_state, self._log1)

    def step(
        self, t: float, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> FloatArray:  # fmt: skip
        """The compiled tick at row 0 of a one-row record, or the Pinocchio measurement and
        :meth:`_measured_law`."""
        n = self.n
        x, log = self._x1, self._log1
        x[:n] = q
        x[n:] = qd
        if self._tree is not None:
            path = self._path1
            path[0, 0] = x_d
            path[1, 0] = v_d
            path[2, 0] = a_d
            self._python_tick(x, path)
            return log.v_cmd[0].copy()
        X, J, e, ed, edd, A = self.errors(q, qd, x_d, v_d, a_d)
        log.X[0], log.e[0], log.ed[0], log.edd[0] = X, e, ed, edd
        log.sigma_min[0] = np.linalg.svd(J, compute_uv=False)[-1]
        self._measured_law(x, np.ascontiguousarray(J), A, x_d, v_d, a_d)
        return log.v_cmd[0].copy()
