"""``voltarm compare``: several controllers or settings side by side on the same scenarios.

Every pair of a scenario and a variant is built (validated) before the first run, so that an
invalid variant stops the comparison before any work, then run one after the other in this
process. The folder (assembled aside and renamed into place, as a run folder) holds the table
(markdown and CSV), every run's record, the spec, and overlay figures of error and voltage per
scenario. A Ctrl-C keeps the runs done.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from voltarm.errors import ConfigError, VoltarmError
from voltarm.studies.point_records import thinned
from voltarm.studies.spec import CompareSpec, read_spec
from voltarm.studies.table import StudyResult, write_tables

#: The keys of a comparison's rows, before the metrics.
COMPARE_KEYS = ("scenario", "variant")


def compare(
    spec_path: str | Path, out: str | Path, progress: Callable[[str], None] = print
) -> StudyResult:
    """Run every variant on every scenario, one after the other; write the table (markdown and
    CSV), every run's record, and overlay figures of error and voltage per scenario.

    Raises:
        ConfigError: A pair that does not build (before any run).
        RunDirectoryError: The comparison was interrupted (the runs done are kept).
    """
    from voltarm.errors import RunDirectoryError
    from voltarm.runs import check_parent, write_folder

    spec_path = Path(spec_path)
    spec = read_spec(spec_path, CompareSpec)
    out = check_parent(out)
    built = _build_pairs(spec, spec_path.resolve().parent)
    rows, results, interrupted = _run_pairs(built, spec, progress)

    def fill(folder: Path) -> None:
        write_tables(folder, rows, COMPARE_KEYS)
        (folder / "spec.yaml").write_text(spec_path.read_text())
        for scen_name, by_variant in results.items():
            for var_name, result in by_variant.items():
                kept = result if spec.record_every == 1 else thinned(result, spec.record_every)
                kept.save(folder / f"{scen_name}__{var_name}.npz")

    folder = write_folder(out, spec.name, fill)
    _figures(folder, rows, results, progress)
    if interrupted:
        raise RunDirectoryError(
            f"compare interrupted: the {len(rows)} runs done are kept in {folder}"
        )
    return StudyResult(folder, rows)


def _build_pairs(spec: CompareSpec, base: Path) -> dict[tuple[str, str], Any]:
    """Every ``(scenario, variant)`` pair's experiment: the scenario's config with the spec's
    ``common``, the scenario's ``set`` and the variant's updates (dotted paths or whole
    sections, like ``--set controller={...}``), in that order."""
    from voltarm.config import load_config
    from voltarm.experiment import Experiment

    built: dict[tuple[str, str], Any] = {}
    for scen_name, scen in spec.scenarios.items():
        for var_name, updates in spec.variants.items():
            merged = {**spec.common, **scen.set, **updates}
            try:
                built[scen_name, var_name] = Experiment.build(
                    load_config(base / scen.config, updates=merged)
                )
            except VoltarmError as exc:
                raise ConfigError(f"compare {scen_name} / {var_name}: {exc}") from exc
    return built


def _run_pairs(
    built: dict[tuple[str, str], Any], spec: CompareSpec, progress: Callable[[str], None]
) -> tuple[list[dict[str, Any]], dict[str, dict[str, Any]], bool]:
    """Run the pairs in order: the rows, the results by scenario and variant, and whether a
    Ctrl-C stopped the comparison (after the run it stopped, kept as failed)."""
    from voltarm.analysis import summary
    from voltarm.errors import RunInterruptedError, SimulationError

    rows: list[dict[str, Any]] = []
    results: dict[str, dict[str, Any]] = {scen: {} for scen in spec.scenarios}
    for (scen_name, var_name), exp in built.items():
        progress(f"compare: {scen_name} / {var_name}")
        interrupted = False
        try:
            result = exp.run()
            metrics = summary(result)
        except SimulationError as exc:
            result = exc.result
            metrics = summary(result) | {"status": "failed", "error": str(exc)}
            interrupted = isinstance(exc, RunInterruptedError)
        results[scen_name][var_name] = result
        rows.append({"scenario": scen_name, "variant": var_name, **metrics})
        if interrupted:
            return rows, results, True
    return rows, results, False


def _figures(
    folder: Path,
    rows: list[dict[str, Any]],
    results: dict[str, dict[str, Any]],
    progress: Callable[[str], None],
) -> None:
    """The overlay figures per scenario: an optional product (a failure is a warning; the
    table and the records are kept)."""
    from voltarm.analysis.plots import plot_overlays

    try:
        figures = folder / "figures"
        figures.mkdir(exist_ok=True)
        for scen_name, by_variant in results.items():
            statuses = {r["variant"]: r["status"] for r in rows if r["scenario"] == scen_name}
            if by_variant:
                plot_overlays(by_variant, figures, scen_name, statuses)
            if any(len(r) and "temperature" in r for r in by_variant.values()):
                from voltarm.analysis.heating import plot_heating

                plot_heating(by_variant, figures / f"heating_{scen_name}.png", statuses)
    except Exception as exc:
        progress(f"voltarm: warning: compare figures not written: {type(exc).__name__}: {exc}")
