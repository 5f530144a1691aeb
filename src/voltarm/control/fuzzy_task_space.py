"""The paper's controller: discrete-time, model-free task-space voltage control with an adaptive
fuzzy estimator of the lumped uncertainty (paper sections 3-4; ``docs/controller.md``).

At tick k, from the measured ``q, qd`` and the desired ``X_d, V_d, A_d`` at ``t = k T``:

    X_k = fk(q),   V_k = J(q) qd,   A_k = (V_k - V_{k-1}) / T   (A_0 = 0)
    e = X_d - X_k,   ed = V_d - V_k,   edd = A_d - A_k
    Jh = jacobian_scale * J(q)                                     (kinematic uncertainty)
    s = Jh^-1 (edd + kd ed + kp e)
    v = Jh^-1 (A_d + kd ed + kp e) + f(e, ed, edd)                 (eq. 16)
    ybar_i^l += alpha * w_i^l * s_i                                (eq. 29)

``f`` is :class:`~voltarm.control.fuzzy.AdaptiveFuzzyEstimator`, one system per motor, whose
premise is either the task-space components ``(e_i, ed_i, edd_i)`` (needs as many task coordinates
as joints) or their joint-space projections ``Jh^-1 e``, ``Jh^-1 ed``, ``Jh^-1 edd``. The
saturation of eq. 16 at ``±v_max`` is the amplifier's (:meth:`MotorBank.saturate`).

The task (:class:`~voltarm.robot.Task`) may have fewer or more coordinates m than the n joints:
``Jh^-1`` is then the damped least-squares inverse ``Jh^+`` (exact inverse for a square Jh by
default), and a redundant arm may add a null-space posture term
``(I - Jh^+ Jh) k_null (q_posture - q)`` [V] to the voltage.

The law's one implementation is :func:`voltarm.kernels.fuzzy.fuzzy_law`, given the measured task
errors and Jacobian; the compiled tick :func:`~voltarm.kernels.fuzzy.fuzzy_tick` measures them
with :func:`voltarm.kernels.task.measure_task` (position and pose tasks), and for joints the
kernels do not know :meth:`FuzzyTaskSpaceController.step` measures them with Pinocchio and calls
the same law.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field, PositiveFloat, model_validator

from voltarm.actuators import MotorBank
from voltarm.control.base import Controller, ControllerParams, register
from voltarm.control.common import kernel_tree, task_kernel
from voltarm.control.fuzzy import AdaptiveFuzzyEstimator
from voltarm.errors import ConfigError
from voltarm.kernels.fuzzy import FuzzyLog, FuzzyParams, FuzzyState, fuzzy_law_step, fuzzy_step
from voltarm.kernels.loop import ControllerKernel
from voltarm.kernels.rigid_body import Tree
from voltarm.robot import Robot, Task
from voltarm.validation import StrictModel

FloatArray = np.ndarray


class MembershipSet(StrictModel):
    """The two Gaussian sets of one input: N at ``-center``, P at ``+center``, width ``width``.

    A bare number ``c`` means ``center = width = c``.
    """

    center: PositiveFloat
    width: PositiveFloat

    @model_validator(mode="before")
    @classmethod
    def _from_number(cls, data: Any) -> Any:
        if isinstance(data, int | float) and not isinstance(data, bool):
            return {"center": data, "width": data}
        return data


class Memberships(StrictModel):
    """Membership sets of the three inputs (defaults of docs/controller.md, task-space units)."""

    e: MembershipSet = MembershipSet(center=0.1, width=0.1)  # [m]
    ed: MembershipSet = MembershipSet(center=0.5, width=0.5)  # [m/s]
    edd: MembershipSet = MembershipSet(center=5.0, width=5.0)  # [m/s^2]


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

    @property
    def anti_windup_on(self) -> bool:
        """``anti_windup`` resolved: ``auto`` is on with ``gains: auto``."""
        if isinstance(self.anti_windup, bool):
            return self.anti_windup
        return self.gains == "auto"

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


@register("fuzzy_task_space", FuzzyTaskSpaceParams)
class FuzzyTaskSpaceController(Controller):
    """Model-free task-space voltage control with an adaptive fuzzy estimator (eqs. 16, 29)."""

    def __init__(
        self,
        robot: Robot,
        motors: MotorBank,
        sampling_period: float,
        params: FuzzyTaskSpaceParams,
        task: Task | None = None,
        compiled: bool = True,
    ) -> None:
        super().__init__(robot, motors, sampling_period)
        self.params = params
        self.task = task if task is not None else Task(robot)
        n = robot.nv
        m = self.task.m
        self.n, self.m = n, m
        premise = params.premise
        if premise == "auto":
            premise = "task" if m == n else "joint"
        if premise == "task" and m != n:
            raise ConfigError(
                f"controller.premise: 'task' needs as many task coordinates as joints "
                f"({m} task, {n} joints); use premise: joint (or auto)"
            )
        inverse = params.inverse
        if inverse == "auto":
            inverse = "exact" if m == n and params.damping == 0.0 else "dls"
        if inverse == "exact" and m != n:
            raise ConfigError(
                f"controller.inverse: 'exact' needs a square Jacobian ({m} task, {n} joints); "
                "use inverse: dls (or auto)"
            )
        self.premise = premise
        self.inverse = inverse
        ns = params.null_space
        self._k_null = float(ns.gain)
        self._d_null = float(ns.damping)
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
        self._joint_premise = premise == "joint"
        # One tick's record; the telemetry is a view of its row 0 (the voltage is the output).
        self._log1 = self._new_log(1)
        self.telemetry = {
            name: arr.reshape(arr.shape[1:])
            for name, arr in self._log1._asdict().items()
            if name != "v_cmd"
        }
        self._x1 = np.zeros(2 * n)  # the tick's inputs from step()
        self._path1 = np.zeros((3, 1, 3))
        self._params = self._kernel_params()
        #: The kinematics of the compiled tick (None: measured with Pinocchio, for joints the
        #: kernels do not know, or ``compiled=False``).
        self._tree: Tree | None = kernel_tree(robot) if compiled else None
        self.reset()

    def _new_log(self, ticks: int) -> FuzzyLog:
        n, m = self.n, self.m
        return FuzzyLog(
            np.zeros((ticks, n)), np.zeros((ticks, 3)), np.zeros((ticks, m)),
            np.zeros((ticks, m)), np.zeros((ticks, m)), np.zeros((ticks, n)),
            np.zeros((ticks, n)), np.zeros((ticks, *self.estimator.ybar.shape)), np.zeros(ticks),
        )  # fmt: skip

    def _kernel_params(self) -> FuzzyParams:
        """Parameters of :func:`voltarm.kernels.fuzzy.fuzzy_tick` and
        :func:`~voltarm.kernels.fuzzy.fuzzy_law`."""
        p = self.params
        est = self.estimator
        return FuzzyParams(
            task=task_kernel(self.task, self.T),
            kp=float(p.kp),
            kd=float(p.kd),
            scale=float(p.jacobian_scale),
            exact=self.inverse == "exact",
            damping=float(p.damping),
            joint_premise=self._joint_premise,
            centers=np.array(est.centers, dtype=float),
            inv_sigma=1.0 / np.asarray(est.widths, dtype=float),
            bits=np.ascontiguousarray(est.rule_bits.T, dtype=float),
            alpha=float(est.alpha),
            k_null=self._k_null,
            d_null=self._d_null,
            vscale=self.voltage_scale.copy(),
            v_limit=np.array(self.motors.v_max, dtype=float),
            anti_windup=bool(p.anti_windup_on),
        )

    def _resolve_scale(self, value: Any, robot: Robot, motors: MotorBank) -> FloatArray:
        """The voltage scale ``Sigma`` as an n x n matrix [V s^2/rad or V s^2/m] (``"model"``
        at the posture, else at the neutral configuration; an experiment resolves it at the
        initial configuration before)."""
        from voltarm.control.design import voltage_scale_matrix

        q_ref = self._posture if self._posture is not None else robot.neutral()
        return voltage_scale_matrix(value, robot, motors, q_ref)

    @property
    def compiled(self) -> bool:
        """Whether the whole tick (kinematics too) runs in the compiled kernel; else the
        kinematics come from Pinocchio and the law is the same compiled
        :func:`~voltarm.kernels.fuzzy.fuzzy_law`."""
        return self._tree is not None

    def reset(self) -> None:
        """Zero the previous task velocity and restore ``ybar(0)``."""
        self.estimator.reset()
        self._state = FuzzyState(
            flags=np.array([1.0, 1.0 if self._posture is None else 0.0]),
            v_prev=np.zeros(self.m),
            ybar=self.estimator.ybar,
            q_null=np.zeros(self.n) if self._posture is None else self._posture.copy(),
        )
        self._params.task.R_desired[:] = self.task.R_desired
        parts = (self._params, self._state, self._log1)
        self._law_tuples = tuple(map(tuple, parts))
        if self._tree is not None:
            self._tuples = tuple(map(tuple, (self._tree, *parts)))

    def compiled_tick(self, record: dict[str, FloatArray]) -> ControllerKernel | None:
        """The compiled tick, writing into the run's record (``v_cmd`` and the telemetry)."""
        if self._tree is None:
            return None
        log = FuzzyLog(**{name: record[name] for name in FuzzyLog._fields})
        return ControllerKernel(self._tree, self._params, self._state, log, None)

    def step(
        self,
        t: float,
        q: FloatArray,
        qd: FloatArray,
        x_d: FloatArray,
        v_d: FloatArray,
        a_d: FloatArray,
    ) -> FloatArray:
        """Eq. 16 with the estimator, then the update of eq. 29 (see the module docstring):
        the compiled tick, or Pinocchio's kinematics and the compiled law."""
        if self._tree is not None:
            return self._compiled_step(q, qd, x_d, v_d, a_d)
        st, log, n = self._state, self._log1, self.n
        X, R, J = self.task.kinematics(q)
        V = J @ qd
        first = bool(st.flags[0] > 0.5)
        A = np.zeros(self.m) if first else (V - st.v_prev) / self.T
        st.v_prev[:] = V
        e, ed, edd = self.task.errors(X, R, V, A, x_d, v_d, a_d)
        log.X[0], log.e[0], log.ed[0], log.edd[0] = X, e, ed, edd
        log.sigma_min[0] = np.linalg.svd(J, compute_uv=False)[-1]
        x, path = self._x1, self._path1
        x[:n] = q
        x[n:] = qd
        path[2, 0] = a_d
        law: Any = fuzzy_law_step
        law(x, np.ascontiguousarray(J), path, first, *self._law_tuples)
        return log.v_cmd[0].copy()

    def _compiled_step(
        self, q: FloatArray, qd: FloatArray, x_d: FloatArray, v_d: FloatArray, a_d: FloatArray
    ) -> FloatArray:
        n = self.n
        x, path = self._x1, self._path1
        x[:n] = q
        x[n:] = qd
        path[0, 0] = x_d
        path[1, 0] = v_d
        path[2, 0] = a_d
        step: Any = fuzzy_step
        step(x, path, *self._tuples)
        return self._log1.v_cmd[0].copy()
