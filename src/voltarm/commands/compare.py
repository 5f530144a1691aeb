"""``voltarm compare SPEC``: several controllers or settings side by side on the same scenarios
(:mod:`voltarm.studies.compare`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("compare", help="several controllers or settings on the same scenarios")
    p.add_argument("spec", help="compare spec YAML (see configs/compare_scara.yaml)")
    p.add_argument("--out", default="runs", help="parent folder of the study's folder")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the comparison; print its table and where it was written."""
    from voltarm.studies.compare import COMPARE_KEYS, compare
    from voltarm.studies.table import format_counts, markdown_table

    study = compare(args.spec, Path(args.out))
    print(markdown_table(study.rows, COMPARE_KEYS))
    print(f"compare folder: {study.folder}  ({format_counts(study.rows)})")
    return 0
