"""``voltarm sweep SPEC``: a grid, a seeded random study or a Monte Carlo study (``samples:``)
over config keys, on Dask (:mod:`voltarm.studies.sweep`); a rerun resumes it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from voltarm.cli_args import at_least, count


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser(
        "sweep", help="a grid, random or Monte Carlo study over config keys, on Dask"
    )
    p.add_argument("spec", help="sweep spec YAML (see configs/sweep_scara_jacobian.yaml, "
                   "configs/sweep_montecarlo_scara.yaml)")  # fmt: skip
    p.add_argument("--out", default="runs", help="parent folder of the sweep's folder")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler")
    p.add_argument("--workers", type=count, help="local worker processes (default: cores)")
    p.add_argument("--limit", type=at_least(0), help="run at most N missing points now (0: none)")
    p.add_argument(
        "--retry-failed", action="store_true",
        help="rerun the points that failed (default: they are kept as done; a diverged point "
        "is a result and is always kept)",
    )  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the missing points; print the table (once every point is done; of a Monte Carlo
    study, the probability of success per group and where the figures are) and the counts."""
    from voltarm.safe_yaml import load_json
    from voltarm.studies.montecarlo import CDF_PNG, SCATTER_PNG, STUDY_JSON, summary_lines
    from voltarm.studies.sweep import sweep
    from voltarm.studies.table import format_counts

    study = sweep(args.spec, Path(args.out), scheduler=args.scheduler, workers=args.workers,
                  limit=args.limit, progress=not args.quiet,
                  retry_failed=args.retry_failed)  # fmt: skip
    conclusions = study.folder / STUDY_JSON
    facts = load_json(conclusions.read_bytes(), str(conclusions)) if conclusions.is_file() else {}
    if sum(g.get("n", 0) for g in facts.get("groups", {}).values()) == len(study.rows) > 0:
        print("\n".join(summary_lines(facts)))  # of these rows, not of an earlier, smaller n
        print(f"table: {study.folder / 'table.md'}; figures: {study.folder / CDF_PNG}, "
              f"{study.folder / SCATTER_PNG}")  # fmt: skip
    elif (study.folder / "table.md").is_file():
        print((study.folder / "table.md").read_text())
    print(f"sweep folder: {study.folder}  ({format_counts(study.rows)})")
    return 0
