"""``voltarm sweep SPEC``: a grid or a seeded random study over config keys, on Dask
(:mod:`voltarm.studies.sweep`); a rerun resumes it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from voltarm.cli_args import at_least, count


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("sweep", help="a grid or random study over config keys, on Dask")
    p.add_argument("spec", help="sweep spec YAML (see configs/sweep_scara_jacobian.yaml)")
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
    """Run the missing points; print the table (once every point is done) and the counts."""
    from voltarm.studies.sweep import sweep
    from voltarm.studies.table import format_counts

    study = sweep(args.spec, Path(args.out), scheduler=args.scheduler, workers=args.workers,
                  limit=args.limit, progress=not args.quiet,
                  retry_failed=args.retry_failed)  # fmt: skip
    if (study.folder / "table.md").is_file():
        print((study.folder / "table.md").read_text())
    print(f"sweep folder: {study.folder}  ({format_counts(study.rows)})")
    return 0
