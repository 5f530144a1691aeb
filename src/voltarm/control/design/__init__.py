"""The rule of ``controller.gains: auto`` of the paper's controller (docs/gains.md, section 3),
one module per part; :meth:`voltarm.control.FuzzyTaskSpaceParams.resolve` applies it.

1. ``Sigma`` from the nominal model at the initial configuration
   (:mod:`~voltarm.control.design.voltage_scale`, which also turns any ``voltage_scale`` into
   its matrix).
2. kd from the delay the law does not model; 3. kp for critical damping; 4. alpha from the
   estimator's loop; 6. the linearised loop must decay, else the bandwidth is scaled back
   (:mod:`~voltarm.control.design.bandwidth`).
5. A redundant arm's null-space posture at a fifth of the velocity loop's rate (``bandwidth``),
   stiffened while the ideal closed loop comes close to a joint limit
   (:mod:`~voltarm.control.design.null_space`).
7. The premise sets widened with the path; 8. widened against what the estimator can learn
   (:mod:`~voltarm.control.design.premise_sets`).
9. Anti-windup on with ``gains: auto`` (``anti_windup: auto``, resolved with ``premise`` and
   ``inverse`` by :meth:`~voltarm.control.FuzzyTaskSpaceParams.resolved_for`; the law is
   :func:`voltarm.control.fuzzy.adapt`).

:func:`~voltarm.control.design.resolve.resolve_gains` puts rules 1 to 8 together for a
parameter model. Values that the configuration sets explicitly are kept; the chosen ones are
stated in the run's ``config.yaml`` and ``summary.json``.
"""

from voltarm.control.design.bandwidth import ALPHA_RATE, FACTORS, KAPPA, AutoGains, auto_gains
from voltarm.control.design.null_space import keep_null_space_inside
from voltarm.control.design.premise_sets import premise_widths, widen_for_projection
from voltarm.control.design.resolve import resolve_gains
from voltarm.control.design.voltage_scale import model_voltage_scale, voltage_scale_matrix

__all__ = [
    "ALPHA_RATE",
    "FACTORS",
    "KAPPA",
    "AutoGains",
    "auto_gains",
    "keep_null_space_inside",
    "model_voltage_scale",
    "premise_widths",
    "resolve_gains",
    "voltage_scale_matrix",
    "widen_for_projection",
]
