"""The paper's controller: discrete-time, model-free task-space voltage control with an adaptive
fuzzy estimator of the lumped uncertainty (paper sections 3-4; ``docs/controller.md``).

At tick k, from the measured ``q, qd`` and the desired ``X_d, V_d, A_d`` at ``t = k T``:

    X_k = fk(q),   V_k = J(q) qd,   A_k = (V_k - V_{k-1}) / T   (A_0 = 0)
    e = X_d - X_k,   ed = V_d - V_k,   edd = A_d - A_k
    Jh = jacobian_scale * J(q)                                     (kinematic uncertainty)
    s = Sigma Jh^-1 (edd + kd ed + kp e)
    v = Sigma Jh^-1 (A_d + kd ed + kp e) + f(e, ed, edd)           (eq. 16)
    ybar_i^l += alpha * w_i^l * s_i                                (eq. 29)

``f`` is the estimator of :mod:`voltarm.control.fuzzy`, one system per motor, whose premise is
either the task-space components ``(e_i, ed_i, edd_i)`` (needs as many task coordinates as
joints) or their joint-space projections ``Jh^-1 e``, ``Jh^-1 ed``, ``Jh^-1 edd``. ``Sigma`` is
the voltage scale (the identity in the paper's law; :mod:`voltarm.control.design`). The
saturation of eq. 16 at ``±v_max`` is the amplifier's, in the plant: the controller returns the
unsaturated ``v_cmd``.

The task (:class:`~voltarm.robot.Task`) may have fewer or more coordinates m than the n joints:
``Jh^-1`` is then the damped least-squares inverse ``Jh^+`` (exact inverse for a square Jh by
default), and a redundant arm may add a null-space posture term
``Sigma (I - Jh^+ Jh) (k_null (q_posture - q) - d_null qd)`` [V] to the voltage.

The law's one implementation is :func:`fuzzy_law`, given the measured task errors and Jacobian;
the compiled tick :func:`fuzzy_tick` measures them with
:func:`voltarm.control.common.measure_into` (position and pose tasks), and for joints the kernels
do not know :meth:`FuzzyTaskSpaceController.step` measures them with Pinocchio and calls the same
law. ``premise``, ``inverse``, ``anti_windup`` and ``gains: auto`` are resolved once, by
:meth:`FuzzyTaskSpaceParams.resolve` (the rule of ``gains: auto`` is :mod:`voltarm.control.design`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, PositiveFloat

from voltarm.actuators import MotorBank
from voltarm.control.base import ControllerParams, Resolved, register
from voltarm.control.common import (
    NullSpace,
    TaskController,
    TaskState,
    choose_inverse,
    measure_into,
)
from voltarm.control.fuzzy import (
    AdaptiveFuzzyEstimator,
    Memberships,
    adapt,
    centre_average,
    normalised_weights,
)
from voltarm.errors import ConfigError
from voltarm.kernels.dispatch import register_tick
from voltarm.kernels.jit import inner
from voltarm.kernels.task import TaskLaw, damped_apply, inverse_apply
from voltarm.kernels.tree import Tree
from voltarm.robot import Robot, Task
from voltarm.sim.lumped import LumpedLaw

if TYPE_CHECKING:
    from voltarm.control.base import ControllerSetting

FloatArray = np.ndarray


class FuzzyTaskSpaceParams(ControllerParams):
    """Parameters of the paper's controller.

    Attributes:
        kp: Position gain [1/s^2].
        kd: Velocity gain [1/s].
        alpha: Adaptation gain of eq. 29 (0 switches adaptation off).
        jacobian_scale: The controller uses ``Jh = jacobian_scale * J`` (0.8 in the paper).
        premise: ``"task"``: inputs ``(e_i, ed_i, edd_i)``; ``"joint"``: their projections by
            ``Jh^-1``; ``"auto"``: task when the task has as many coordinates as joints.
        inverse: ``"exact"`` (square Jh only), ``"dls"`` (damped least squares), or ``"auto"``
            (exact when square).
        damping: lambda of the damped least-squares inverse [m/rad].
        null_space: Posture term for redundant arms.
        membership: Centers and widths of the input sets.
        initial_consequents: ``ybar(0)`` [V].
        voltage_scale: ``Sigma``, the voltages per unit of joint acceleration that turn the
            law's acceleration terms into volts [V s^2/rad, or V s^2/m for a prismatic joint]:
            a number (``Sigma = c I``), a list (a diagonal), an n x n matrix, or ``"model"``:
            ``diag(r R / Km) (D(q) + diag(J / r^2))`` of the nominal model at the initial
            configuration (see :mod:`voltarm.control.design`). The paper's law is ``Sigma = I``.
        gains: ``"manual"``: the gains as given; ``"auto"``: ``kp``, ``kd``, ``alpha``, the
            voltage scale and the null-space gains that the configuration does not set are
            chosen from the nominal model and the sampling period
            (:func:`voltarm.control.design.auto_gains`).
        anti_windup: The estimator stops adapting into saturation: while a motor's commanded
            voltage is at or beyond its ``v_max`` and its ``s`` would drive it further, that
            motor's consequents are not updated (conditional integration of eq. 29), and every
            consequent is kept within ``±v_max`` (a projection: an estimate beyond what the
            amplifier can apply is wind-up). ``auto`` (the default): on with ``gains: auto``,
            off with manual gains (the paper's law as written; Simulations 1 and 2 never
            command more than 27 V of their 40 V, so their records are the same either way).
    """

    gains: Literal["manual", "auto"] = "manual"
    anti_windup: bool | Literal["auto"] = "auto"
    voltage_scale: PositiveFloat | list[PositiveFloat] | list[list[float]] | Literal["model"] = 1.0
    kp: PositiveFloat = 388.0
    kd: PositiveFloat = 108.0
    alpha: float = Field(default=0.285, ge=0.0)
    jacobian_scale: PositiveFloat = 1.0
    premise: Literal["auto", "task", "joint"] = "auto"
    inverse: Literal["auto", "exact", "dls"] = "auto"
    damping: float = Field(default=0.0, ge=0.0)
    null_space: NullSpace = NullSpace()
    membership: Memberships = Memberships()
    initial_consequents: float = 0.0

    def resolved_for(self, n: int, m: int) -> FuzzyTaskSpaceParams:
        """These parameters with ``premise``, ``inverse`` and ``anti_windup`` chosen for n
        joints and an m-coordinate task: ``premise: auto`` is task for a square task, else
        joint; ``inverse: auto`` is :func:`~voltarm.control.common.choose_inverse`'s;
        ``anti_windup: auto`` is on with ``gains: auto``. Resolved parameters come back as
        they are.

        Raises:
            ConfigError: For ``premise: task`` or ``inverse: exact`` with a task that is not
                square.
        """
        premise = self.premise
        if premise == "auto":
            premise = "task" if m == n else "joint"
        if premise == "task" and m != n:
            raise ConfigError(
                f"controller.premise: 'task' needs as many task coordinates as joints "
                f"({m} task, {n} joints); use premise: joint (or auto)"
            )
        inverse = choose_inverse(self.inverse, m, n, float(self.damping))
        auto_on = self.gains == "auto"
        anti_windup = self.anti_windup if isinstance(self.anti_windup, bool) else auto_on
        if (premise, inverse, anti_windup) == (self.premise, self.inverse, self.anti_windup):
            return self
        update = {"premise": premise, "inverse": inverse, "anti_windup": anti_windup}
        return self.model_copy(update=update)

    def resolve(self, setting: ControllerSetting) -> Resolved:
        """Every ``auto`` resolved once for the run: :meth:`resolved_for`, then the rule of
        :mod:`voltarm.control.design` (``gains: auto``, ``voltage_scale: model`` at the
        initial configuration, the premise sets and, for a redundant arm, a null-space posture
        that keeps the joints inside their limits)."""
        from voltarm.control.design import keep_null_space_inside, resolve_gains

        set_null = "null_space" in self.model_fields_set and bool(
            self.null_space.model_fields_set & {"gain", "damping"}
        )
        params = self.resolved_for(setting.robot.nv, setting.task.m)
        params, auto = resolve_gains(params, setting)
        motion = None
        if auto is not None and setting.task.m < setting.robot.nv:
            params, auto, motion = keep_null_space_inside(params, auto, setting, set_null)
        return Resolved(params, auto, motion)


class FuzzyTaskSpaceKernelParams(NamedTuple):
    """What :func:`fuzzy_tick` and :func:`fuzzy_law` take, constant over a run.

    Attributes:
        law: The task and the inverse of ``Jh = scale J``.
        kp: Position gain [1/s^2]. kd: Velocity gain [1/s].
        joint_premise: The fuzzy premise is ``Jh^-1 (e, ed, edd)`` (else ``(e, ed, edd)``).
        centers: Membership centers of the three inputs, (3,). inv_sigma: Their inverse
            widths, (3,). bits: Rule table, 1 where rule l uses the P set of input j, (3, rules).
        alpha: Adaptation gain of eq. 29.
        k_null: Null-space posture gain (0: off). d_null: Null-space damping gain.
        vscale: The voltage scale ``Sigma`` [V s^2/rad] (the identity in the paper's law), (n, n).
        v_limit: The amplifier's limits [V], (n,), for ``anti_windup``.
        anti_windup: Whether the estimator stops adapting into saturation.
    """

    law: TaskLaw
    kp: float
    kd: float
    joint_premise: bool
    centers: np.ndarray
    inv_sigma: np.ndarray
    bits: np.ndarray
    alpha: float
    k_null: float
    d_null: float
    vscale: np.ndarray
    v_limit: np.ndarray
    anti_windup: bool


class FuzzyTaskSpaceState(NamedTuple):
    """What the controller carries from tick to tick (updated in place).

    Attributes:
        task: The task measurement's memory.
        posture_pending: ``[1.0]`` while the null-space posture is still to take from q.
        ybar: The consequents ``ybar_i^l`` [V], (n, rules).
        q_null: The null-space posture, (n,) [rad].
    """

    task: TaskState
    posture_pending: np.ndarray
    ybar: np.ndarray
    q_null: np.ndarray


class FuzzyTaskSpaceLog(NamedTuple):
    """The per-tick record; the tick writes row k of each array.

    Attributes:
        v_cmd: Commanded voltage [V], (N, n). X: Task position [m], (N, 3).
        e, ed, edd: Task errors, (N, m). s: Sliding variable, (N, n).
        f: Estimator output [V], (N, n). ybar: Consequents used at the tick [V], (N, n, rules).
        sigma_min: Smallest singular value of the task Jacobian, (N,).
    """

    v_cmd: np.ndarray
    X: np.ndarray
    e: np.ndarray
    ed: np.ndarray
    edd: np.ndarray
    s: np.ndarray
    f: np.ndarray
    ybar: np.ndarray
    sigma_min: np.ndarray


# inlined into fuzzy_tick (numba IR): compiled apart, it is a library whose optimisation and
# machine code fuzzy_tick's repeats (0.8 s of a first run)
@njit(cache=True, error_model="numpy", inline="always")
def fuzzy_law(
    k: int, x: np.ndarray, J: np.ndarray, A_d: np.ndarray, prm: FuzzyTaskSpaceKernelParams,
    st: FuzzyTaskSpaceState, log: FuzzyTaskSpaceLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """The paper's law given tick k's measurement: the task errors in row k of ``log.e, ed,
    edd``, the task Jacobian J (m, n, unscaled) at the measured ``x = [q, qd, ...]``, and the
    desired acceleration ``A_d`` (row k). Writes ``v_cmd, s, f, ybar`` of row k and updates the
    consequents (eq. 29, :func:`voltarm.control.fuzzy.adapt`); the first call takes the
    null-space posture from q when it is pending."""
    n = J.shape[1]
    m = J.shape[0]
    n_rhs = 5 if prm.joint_premise else 2
    rows = prm.law.task.rows
    m_lin = rows.shape[0]
    Jh = np.empty((m, n))
    rhs = np.empty((m, n_rhs))
    kp, kd = prm.kp, prm.kd
    for i in range(m):
        for c in range(n):
            Jh[i, c] = prm.law.scale * J[i, c]
        e, ed, edd = log.e[k, i], log.ed[k, i], log.edd[k, i]
        pd = kd * ed + kp * e
        a_des = A_d[k, rows[i]] if i < m_lin else 0.0
        rhs[i, 0] = a_des + pd
        rhs[i, 1] = edd + pd
        if prm.joint_premise:
            rhs[i, 2] = e
            rhs[i, 3] = ed
            rhs[i, 4] = edd
    if (prm.k_null > 0.0 or prm.d_null > 0.0) and st.posture_pending[0] > 0.5:
        for i in range(n):  # a loop: a slice copy compiles numba's shape error
            st.q_null[i] = x[i]
        st.posture_pending[0] = 0.0
    sol = inverse_apply(Jh, rhs, prm.law.exact, prm.law.damping)
    weights = np.empty((n, prm.bits.shape[1]))
    u = np.empty(3)
    for i in range(n):
        if prm.joint_premise:
            u[0], u[1], u[2] = sol[i, 2], sol[i, 3], sol[i, 4]
        else:
            u[0], u[1], u[2] = log.e[k, i], log.ed[k, i], log.edd[k, i]
        normalised_weights(u, prm.centers, prm.inv_sigma, prm.bits, weights[i])
        f = centre_average(st.ybar[i], weights[i])
        for rule in range(weights.shape[1]):
            log.ybar[k, i, rule] = st.ybar[i, rule]
        s = 0.0
        u0 = 0.0
        for c in range(n):
            s += prm.vscale[i, c] * sol[c, 1]
            u0 += prm.vscale[i, c] * sol[c, 0]
        log.v_cmd[k, i] = u0 + f
        log.s[k, i] = s
        log.f[k, i] = f
    if prm.k_null > 0.0 or prm.d_null > 0.0:
        # the null-space term, Sigma (I - Jh^+ Jh) (k_null (q_null - q) - d_null qd)
        P = damped_apply(Jh, Jh, prm.law.damping)
        posture = np.empty(n)
        for i in range(n):
            acc = 0.0
            for c in range(n):
                nk = (1.0 if i == c else 0.0) - P[i, c]
                acc += nk * prm.k_null * (st.q_null[c] - x[c]) - nk * prm.d_null * x[n + c]
            posture[i] = acc
        for i in range(n):
            acc = 0.0
            for c in range(n):
                acc += prm.vscale[i, c] * posture[c]
            log.v_cmd[k, i] += acc
    if prm.alpha != 0.0:
        adapt(st.ybar, weights, log.s[k], log.v_cmd[k], prm.alpha, prm.v_limit, prm.anti_windup)


@inner
def fuzzy_tick(
    k: int, x: np.ndarray, X_d: np.ndarray, V_d: np.ndarray, A_d: np.ndarray, tree: Tree,
    prm: FuzzyTaskSpaceKernelParams, st: FuzzyTaskSpaceState, log: FuzzyTaskSpaceLog,
) -> None:  # fmt: skip  # pragma: no cover - compiled
    """Tick k: the task measurement into row k of ``log``, then :func:`fuzzy_law` (eq. 16 with
    the estimator, then the update of eq. 29)."""
    J, _, _ = measure_into(k, x, X_d, V_d, A_d, tree, prm.law, st.task, log)
    fuzzy_law(k, x, J, A_d, prm, st, log)


register_tick(FuzzyTaskSpaceKernelParams, fuzzy_tick)


@njit(cache=True, error_model="numpy")
def fuzzy_step(
    x: np.ndarray, path: np.ndarray, tree: tuple, prm: tuple, st: tuple, log: tuple
) -> None:  # pragma: no cover - compiled
    """:func:`fuzzy_tick` at row 0, for a call from Python: the named tuples come as
    plain tuples (cheaper to pass) and ``path`` stacks ``X_d, V_d, A_d`` as (3, 1, 3)."""
    fuzzy_tick(0, x, path[0], path[1], path[2], Tree(*tree), FuzzyTaskSpaceKernelParams(*prm),
               FuzzyTaskSpaceState(*st), FuzzyTaskSpaceLog(*log))  # fmt: skip


@njit(cache=True, error_model="numpy")
def fuzzy_law_step(
    x: np.ndarray, J: np.ndarray, path: np.ndarray, prm: tuple, st: tuple, log: tuple
) -> None:  # pragma: no cover - compiled
    """:func:`fuzzy_law` at row 0, for a call from Python with a measurement from elsewhere
    (Pinocchio, for joints the kernels do not know); the named tuples as plain tuples."""
    fuzzy_law(0, x, J, path[2], FuzzyTaskSpaceKernelParams(*prm), FuzzyTaskSpaceState(*st),
              FuzzyTaskSpaceLog(*log))  # fmt: skip


@register("fuzzy_task_space", FuzzyTaskSpaceParams)
class FuzzyTaskSpaceController(TaskController):
    """Model-free task-space voltage control with an adaptive fuzzy estimator (eqs. 16, 29)."""

    params: FuzzyTaskSpaceParams

    def __init__(
        self,
        robot: Robot,
        motors: MotorBank,
        sampling_period: float,
        params: FuzzyTaskSpaceParams,
        task: Task | None = None,
        compiled: bool = True,
    ) -> None:
        task = task if task is not None else Task(robot)
        n = robot.nv
        params = params.resolved_for(n, task.m)
        ns = params.null_space
        if ns.posture is not None and len(ns.posture) != n:
            raise ConfigError(
                f"controller.null_space.posture: {len(ns.posture)} values for {n} joints"
            )
        self._posture = None if ns.posture is None else np.array(ns.posture, dtype=float)
        self.voltage_scale = self._resolve_scale(params.voltage_scale, robot, motors)
        mb = params.membership
        self.estimator = AdaptiveFuzzyEstimator(
            n,
            centers=[mb.e.center, mb.ed.center, mb.edd.center],
            widths=[mb.e.width, mb.ed.width, mb.edd.width],
            alpha=params.alpha,
            initial_consequents=params.initial_consequents,
        )
        super().__init__(robot, motors, sampling_period, params, task, compiled)
        parts = (self._kernel_params, self._kernel_state, self._log1)
        self._law_tuples = tuple(map(tuple, parts))
        if self._tree is not None:
            self._tuples = tuple(map(tuple, (self._tree, *parts)))

    @property
    def premise(self) -> str:
        """The fuzzy inputs: ``task`` or ``joint`` (resolved)."""
        return self.params.premise

    @property
    def inverse(self) -> str:
        """The inverse of Jh: ``exact`` or ``dls`` (resolved)."""
        return self.params.inverse

    def _resolve_scale(self, value: Any, robot: Robot, motors: MotorBank) -> FloatArray:
        """The voltage scale ``Sigma`` as an n x n matrix [V s^2/rad or V s^2/m] (``"model"``
        at the posture, else at the neutral configuration; an experiment resolves it at the
        initial configuration before)."""
        from voltarm.control.design.voltage_scale import voltage_scale_matrix

        q_ref = self._posture if self._posture is not None else robot.neutral()
        return voltage_scale_matrix(value, robot, motors, q_ref)

    def _kernel(self) -> tuple[FuzzyTaskSpaceKernelParams, FuzzyTaskSpaceState]:
        """Parameters and state of :func:`fuzzy_tick` and :func:`fuzzy_law`."""
        p, est, n = self.params, self.estimator, self.n
        prm = FuzzyTaskSpaceKernelParams(
            law=self._law(),
            kp=float(p.kp),
            kd=float(p.kd),
            joint_premise=p.premise == "joint",
            centers=np.array(est.centers, dtype=float),
            inv_sigma=1.0 / np.asarray(est.widths, dtype=float),
            bits=np.ascontiguousarray(est.rule_bits.T, dtype=float),
            alpha=float(est.alpha),
            k_null=float(p.null_space.gain),
            d_null=float(p.null_space.damping),
            vscale=self.voltage_scale.copy(),
            v_limit=np.array(self.motors.v_max, dtype=float),
            anti_windup=bool(p.anti_windup),
        )
        state = FuzzyTaskSpaceState(self._task_state, np.ones(1), est.ybar, np.zeros(n))
        return prm, state

    def lumped_law(self) -> LumpedLaw:
        """The known terms of the law's voltage, ``Sigma Jh^+ A`` and the null-space posture,
        for the record's lumped uncertainty ``psi`` (:mod:`voltarm.sim.lumped`)."""
        prm, law = self._kernel_params, self._kernel_params.law
        task = law.task
        return LumpedLaw(task.rows, task.pose, (task.frame_joint, task.frame_rot, task.frame_pos),
                         law.scale, law.exact, law.damping, prm.vscale, prm.k_null, prm.d_null,
                         self._kernel_state.q_null)  # fmt: skip

    def _record_shapes(self) -> dict[str, tuple[int, ...]]:
        n, m = self.n, self.m
        return {
            "v_cmd": (n,), "X": (3,), "e": (m,), "ed": (m,), "edd": (m,), "s": (n,), "f": (n,),
            "ybar": (n, self.estimator.n_rules), "sigma_min": (),
        }  # fmt: skip

    def _log(self, arrays: dict[str, FloatArray]) -> FuzzyTaskSpaceLog:
        return FuzzyTaskSpaceLog(**{name: arrays[name] for name in FuzzyTaskSpaceLog._fields})

    def reset(self) -> None:
        """Zero the previous task velocity, restore ``ybar(0)`` and the posture."""
        super().reset()
        self.estimator.reset()
        st = self._kernel_state
        st.posture_pending[0] = 1.0 if self._posture is None else 0.0
        st.q_null[:] = 0.0 if self._posture is None else self._posture

    def _python_tick(self, x: FloatArray, path: FloatArray) -> None:
        step: Any = fuzzy_step
        step(x, path, *self._tuples)

    def _measured_law(
        self, x: FloatArray, J: FloatArray, A: FloatArray, x_d: FloatArray, v_d: FloatArray,
        a_d: FloatArray,
    ) -> None:  # fmt: skip
        path = self._path1
        path[2, 0] = a_d
        law: Any = fuzzy_law_step
        law(x, J, path, *self._law_tuples)
