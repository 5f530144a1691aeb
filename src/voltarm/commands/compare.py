"""``voltarm compare SPEC``: several controllers or settings side by side on the same scenarios
(:func:`voltarm.study.compare`)."""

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
    from voltarm.study import METRIC_KEYS, _table, compare, format_counts

    study = compare(args.spec, Path(args.out))
    print(_table(study.rows, ["scenario", "variant"], METRIC_KEYS[:6]))
    print(f"compare folder: {study.folder}  ({format_counts(study.rows)})")
    return 0
