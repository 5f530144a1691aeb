"""The rows of a study: the metrics its tables show, how many runs completed, diverged and
failed, and the tables themselves (``table.md``, ``table.csv``, and ``table.tex`` for a paper:
LaTeX with booktabs' rules, errors in mm)."""

from __future__ import annotations

import csv
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from voltarm.analysis.metrics import STATUSES

#: The metrics of a study's CSV table, in its column order.
METRIC_KEYS = (
    "tracking_rms_m",
    "tracking_rms_last_half_m",
    "tracking_max_last_half_m",
    "voltage_max_abs_v",
    "saturation_fraction",
    "energy_j",
    "steps",
    "wall_time_s",
)
#: The metrics of the markdown table (the first six).
TABLE_METRICS = METRIC_KEYS[:6]


@dataclass
class StudyResult:
    """The rows of a study and where they were written."""

    folder: Path
    rows: list[dict[str, Any]] = field(default_factory=list)


def status_counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    """How many rows completed, diverged and failed (a row without a status failed)."""
    counts = dict.fromkeys(STATUSES, 0)
    for row in rows:
        status = row.get("status")
        counts[status if status in counts else "failed"] += 1
    return counts


def format_counts(rows: list[dict[str, Any]]) -> str:
    """``N runs: a completed, b diverged, c failed``."""
    c = status_counts(rows)
    return (
        f"{len(rows)} runs: {c['completed']} completed, {c['diverged']} diverged, "
        f"{c['failed']} failed"
    )


def _reason(row: dict[str, Any]) -> str:
    text = str(row.get("reason") or row.get("error") or "")
    return text.replace("|", "/").replace("\n", " ")


def _ran(row: dict[str, Any]) -> str:
    """How much of its planned run a row simulated, e.g. ``100 %`` or ``4 % (502 of 12000)``."""
    steps, planned = row.get("steps"), row.get("ticks_planned")
    if not isinstance(steps, int | float) or not isinstance(planned, int | float) or planned <= 0:
        return ""
    share = 100.0 * float(steps) / float(planned)
    if steps >= planned:
        return "100 %"
    return f"{share:.3g} % ({int(steps)} of {int(planned)})"


#: Under a table with a run that did not complete: what its metrics in parentheses are.
EARLY_NOTE = (
    "Metrics in parentheses are of a run that did not complete: over the ticks it ran (the "
    "`ran` column), not comparable with the completed runs'."
)


def markdown_table(rows: list[dict[str, Any]], keys: Sequence[str]) -> str:
    """The rows as a markdown table: ``keys``, :data:`TABLE_METRICS`, how much of the run was
    simulated (``ran``), the status (in bold when not ``completed``, its metrics then in
    parentheses) and its reason; then :func:`format_counts` and, when a run did not complete,
    :data:`EARLY_NOTE`."""
    columns = [*keys, *TABLE_METRICS, "ran", "status", "reason"]
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join(["---"] * len(columns)) + "|"]
    early = False
    for row in rows:
        status = str(row.get("status", "failed"))
        cells = [str(row.get(k, "")) for k in keys]
        for m in TABLE_METRICS:
            v = row.get(m)
            text = f"{v:.4g}" if isinstance(v, float) else ("" if v is None else str(v))
            cells.append(text if status == "completed" or not text else f"({text})")
        early = early or (status != "completed" and any(c.startswith("(") for c in cells))
        cells.append(_ran(row))
        cells.append(status if status == "completed" else f"**{status}**")
        cells.append(_reason(row))
        lines.append("| " + " | ".join(cells) + " |")
    note = "\n" + EARLY_NOTE + "\n" if early else ""
    return "\n".join(lines) + "\n\n" + format_counts(rows) + "\n" + note


#: The LaTeX table's header and unit of each metric of :data:`TABLE_METRICS`, and the factor
#: from the metric's unit to the table's.
LATEX_METRICS: dict[str, tuple[str, str, float]] = {
    "tracking_rms_m": ("RMS error", "mm", 1e3),
    "tracking_rms_last_half_m": ("RMS error, 2nd half", "mm", 1e3),
    "tracking_max_last_half_m": ("max error, 2nd half", "mm", 1e3),
    "voltage_max_abs_v": ("max $|v|$", "V", 1.0),
    "saturation_fraction": ("saturated", r"\%", 100.0),
    "energy_j": ("energy", "J", 1.0),
}
_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                  "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                  "^": r"\textasciicircum{}"}  # fmt: skip


def latex_escape(text: str) -> str:
    """``text`` with LaTeX's special characters escaped (``task_pd`` -> ``task\\_pd``)."""
    return "".join(_LATEX_SPECIAL.get(c, c) for c in text)


def _latex_number(value: float) -> str:
    text = f"{value:.4g}"
    if "e" not in text:
        return text
    mantissa, exponent = text.split("e")
    return f"${mantissa}\\times 10^{{{int(exponent)}}}$"


def latex_table(rows: list[dict[str, Any]], keys: Sequence[str]) -> str:
    """The rows as a LaTeX ``tabular`` with booktabs' rules (``\\usepackage{booktabs}``): the
    ``keys``, the metrics of :data:`LATEX_METRICS` in the table's units, how much of the run
    was simulated and the status, one row per run; as in :func:`markdown_table`, a run that did
    not complete has its status in bold and its metrics in parentheses. The counts follow as
    a comment."""
    metrics = [f"{name} [{unit}]" for name, unit, _ in LATEX_METRICS.values()]
    heads = [latex_escape(k) for k in keys] + metrics + ["ran", "status"]
    spec = "l" * len(keys) + "r" * (len(LATEX_METRICS) + 1) + "l"
    lines = [f"\\begin{{tabular}}{{{spec}}}", "\\toprule", " & ".join(heads) + r" \\",
             "\\midrule"]  # fmt: skip
    for row in rows:
        status = str(row.get("status", "failed"))
        cells = [latex_escape(str(row.get(k, ""))) for k in keys]
        for metric, (_, _, factor) in LATEX_METRICS.items():
            v = row.get(metric)
            text = _latex_number(v * factor) if isinstance(v, int | float) else ""
            cells.append(text if status == "completed" or not text else f"({text})")
        cells.append(latex_escape(_ran(row)))
        cells.append(latex_escape(status) if status == "completed" else
                     f"\\textbf{{{latex_escape(status)}}}")  # fmt: skip
        lines.append(" & ".join(cells) + r" \\")
    lines += ["\\bottomrule", "\\end{tabular}", f"% {format_counts(rows)}"]
    return "\n".join(lines) + "\n"


def write_csv(
    path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str], footer: str = ""
) -> None:
    """The rows as CSV with a header of ``columns`` (other keys left out, a missing one
    empty), then ``footer``."""
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
        fh.write(footer)


def write_tables(folder: Path, rows: list[dict[str, Any]], keys: Sequence[str]) -> None:
    """``table.md`` (:func:`markdown_table`), ``table.tex`` (:func:`latex_table`) and
    ``table.csv`` (every metric of :data:`METRIC_KEYS`, the status, its reason and the error;
    the counts in a last comment line) of a comparison or a sweep."""
    (folder / "table.md").write_text(markdown_table(rows, keys))
    (folder / "table.tex").write_text(latex_table(rows, keys))
    c = status_counts(rows)
    counts = f"# {c['completed']} completed, {c['diverged']} diverged, {c['failed']} failed\n"
    columns = [*keys, *METRIC_KEYS, "status", "reason", "error"]
    write_csv(folder / "table.csv", rows, columns, footer=counts)
