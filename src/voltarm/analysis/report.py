"""The check's report: its findings, its verdict, the numbers behind them, what it does not
model (:func:`voltarm.analysis.assess.assess` makes it)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from voltarm.analysis.stability import MARGINAL, LoopCheck

#: The verdicts, worst first.
LEVELS = ("unstable", "at risk", "marginal", "stable")


@dataclass(frozen=True)
class Finding:
    """One thing the check found.

    Attributes:
        level: One of :data:`LEVELS` (not ``stable``). topic: A short tag (``frozen``,
            ``premise``, ``start``, ...). text: One sentence that says what and why.
    """

    level: str
    topic: str
    text: str


@dataclass(frozen=True)
class StabilityReport:
    """The verdict of the check, its findings and what it does not model.

    Attributes:
        verdict: ``"stable"``, ``"marginal"``, ``"at risk"`` or ``"unstable"``.
        reason: The worst finding's sentence (or why it is stable).
        checks: The configurations linearised.
        sampling_period: T [s].
        findings: Everything found, worst first.
        notes: Lines that state what the parts measured (integrator, delay, rehearsal, premise,
            noise, null space).
        not_modelled: What this configuration has that the check does not see.
        figures: The numbers behind the notes, JSON-ready.
    """

    verdict: str
    reason: str
    checks: tuple[LoopCheck, ...] = field(default=())
    sampling_period: float = 0.0
    findings: tuple[Finding, ...] = field(default=())
    notes: tuple[str, ...] = field(default=())
    not_modelled: tuple[str, ...] = field(default=())
    figures: dict[str, Any] = field(default_factory=dict)
    estimator: bool = True

    @property
    def rho_frozen(self) -> float:
        """The largest spectral radius with the estimator frozen over the configurations."""
        return max((c.rho_frozen for c in self.checks), default=float("nan"))

    @property
    def rho(self) -> float:
        """The largest spectral radius with the adaptation linearised (centre of the sets)."""
        return max((c.rho for c in self.checks), default=float("nan"))

    @property
    def rho_worst(self) -> float:
        """The largest worst-case spectral radius over the configurations."""
        return max((c.rho_worst for c in self.checks), default=float("nan"))

    @property
    def stable(self) -> bool:
        """Whether the loop is predicted not to grow (stable, marginal or at risk)."""
        return self.verdict != "unstable"

    @property
    def warns(self) -> bool:
        """Whether ``voltarm run`` should warn (``unstable`` or ``at risk``)."""
        return self.verdict in ("unstable", "at risk")

    def not_modelled_line(self) -> str:
        """``not modelled: ...`` in one line."""
        return "not modelled: " + ("; ".join(self.not_modelled) or "nothing")

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (the start configuration's joints)."""
        first = self.checks[0] if self.checks else None
        return {
            "verdict": self.verdict,
            "reason": self.reason,
            **({} if self.estimator else {"estimator": False}),
            "spectral_radius_frozen": _finite(self.rho_frozen),
            "spectral_radius_adaptive": _finite(self.rho),
            "spectral_radius_adaptive_worst": _finite(self.rho_worst),
            "configurations": len(self.checks),
            "findings": [
                {"level": f.level, "topic": f.topic, "text": f.text} for f in self.findings
            ],
            "notes": list(self.notes),
            "not_modelled": list(self.not_modelled),
            **{k: _plain(v) for k, v in self.figures.items()},
            "joints": [
                {
                    "joint": j.name,
                    "spectral_radius": _finite(j.rho),
                    "tau_v_s": _finite(j.tau_v),
                    "tau_v_over_T": _finite(j.ratio),
                }
                for j in (first.joints if first else ())
            ],
        }

    def table(self) -> str:
        """Plain text: per joint at the start, the radius at each configuration, the notes and
        the findings."""
        lines = [f"{'joint':<22}{'rho':>10}{'tau_v [ms]':>12}{'tau_v/T':>10}  note"]
        if self.checks:
            for j in self.checks[0].joints:
                note = ""
                if j.rho > 1.0 + MARGINAL:
                    note = "unstable alone"
                elif j.ratio < 2.0:
                    note = "velocity loop faster than 2 T"
                lines.append(
                    f"{j.name[:21]:<22}{j.rho:>10.6f}{1e3 * j.tau_v:>12.3g}{j.ratio:>10.3g}  {note}"
                )
        lines.append("")
        if self.estimator:
            head = f"{'configuration':<22}{'rho frozen':>12}{'adaptive':>12}{'(w2 = 1)':>12}"
        else:  # a baseline: its law's one radius
            head = f"{'configuration':<22}{'rho':>12}"
        lines.append(head + f"{'holding / v_max':>17}")
        for c in self.checks:
            where = "start" if c.time is None else f"path t = {c.time:.3g} s"
            share = float(np.max(np.abs(c.holding) / c.v_max))
            radii = f"{c.rho_frozen:>12.6f}"
            if self.estimator:
                radii += f"{c.rho:>12.6f}{c.rho_worst:>12.6f}"
            lines.append(f"{where:<22}{radii}{100 * share:>16.0f}%")
        if self.notes:
            lines.append("")
            lines.extend(self.notes)
        for f in self.findings:
            lines.append(f"{f.level}: {f.text}")
        return "\n".join(lines)


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float | np.floating):
        return _finite(float(value))
    return value
