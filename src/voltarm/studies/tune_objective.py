"""How ``voltarm tune`` scores a trial (:class:`Objective`), to minimise::

    (tracking_rms_last_half_m + orientation_weight * orientation_rms_last_half_rad)
        * (1 + saturation_weight * (saturation_fraction + overdrive))

where ``overdrive`` is how far the largest command after 0.1 s exceeds ``v_max``, as a share of
it (no orientation term for position tasks). A run whose status is not ``completed``
(``failed``, ``diverged``, ...) or whose metrics are not finite scores :data:`PENALTY` and is
recorded with its status and error; the study goes on. A trial of several scenarios scores the
worst (default) or the mean of their values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

#: Objective of a run that did not complete, or whose metrics are not finite [m].
PENALTY = 1.0e3


@dataclass(frozen=True)
class Objective:
    """How a trial's runs are scored (lower is better).

    Attributes:
        aggregate: Over the scenarios: ``worst`` (the largest value) or ``mean``.
        saturation_weight: ``w`` in ``value * (1 + w * saturation_fraction)``.
        orientation_weight: Metres per radian of orientation error added to the position error
            for pose tasks [m/rad].
        penalty: Value of a run that did not complete or has non-finite metrics.
    """

    aggregate: Literal["worst", "mean"] = "worst"
    saturation_weight: float = 1.0
    orientation_weight: float = 1.0
    penalty: float = PENALTY

    def run_value(self, metrics: Mapping[str, Any]) -> tuple[float, str, str]:
        """The value of one run's summary, with its status and error (``""`` if none)."""
        status = str(metrics.get("status", "failed"))
        if status != "completed":
            return self.penalty, status, str(metrics.get("error", ""))
        terms = {
            "tracking_rms_last_half_m": metrics.get("tracking_rms_last_half_m"),
            "orientation_rms_last_half_rad": metrics.get("orientation_rms_last_half_rad", 0.0),
            "saturation_fraction": metrics.get("saturation_fraction", 0.0),
            # undefined for a run of 0.1 s or less: no command after the start to count
            "voltage_ratio_max_after_100ms": metrics.get("voltage_ratio_max_after_100ms") or 0.0,
        }
        for key, v in terms.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                return self.penalty, "failed", f"metric {key} is {v!r}, not a finite number"
        error = float(terms["tracking_rms_last_half_m"])
        error += self.orientation_weight * float(terms["orientation_rms_last_half_rad"])
        # a command beyond v_max counts, not only the clipped ticks: 431 V asked of a 40 V
        # amplifier is a loop that relies on the clip
        overdrive = max(0.0, float(terms["voltage_ratio_max_after_100ms"]) - 1.0)
        saturation = float(terms["saturation_fraction"]) + overdrive
        value = error * (1.0 + self.saturation_weight * saturation)
        if not math.isfinite(value):
            return self.penalty, "failed", "objective is not finite"
        return min(value, self.penalty), status, ""

    def combine(self, values: Sequence[float]) -> float:
        """The trial's value from its scenarios' values."""
        return max(values) if self.aggregate == "worst" else sum(values) / len(values)

    def describe(self, n_scenarios: int) -> str:
        """One line saying what is minimised."""
        base = (
            f"RMS error 2nd half x (1 + {self.saturation_weight:g} (saturation + overdrive "
            "beyond v_max))"
        )
        if n_scenarios == 1:
            return base
        return f"{base}, {self.aggregate} of {n_scenarios} scenarios"
