"""``voltarm plot SOURCE ... --signal e --signal v``: chosen signals of chosen runs or study
points overlaid in one figure file (:mod:`voltarm.studies.plot_sources` finds the records,
:mod:`voltarm.analysis.signal_plots` draws them)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

#: The figure formats ``--out`` may name.
FORMATS = (".png", ".pdf", ".svg")


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("plot", help="overlay chosen signals of runs or study points in a figure")
    p.add_argument(
        "sources", nargs="+", metavar="RUN_OR_POINT",
        help="a run folder, a sweep / Monte Carlo / compare folder (all its records, see "
        "--where), or one record (points/<id>.npz or .json, <scenario>__<variant>.npz)",
    )  # fmt: skip
    p.add_argument("--signal", action="append", default=[], metavar="NAME",
                   help="a recorded signal, e.g. e, v, v_cmd, q, I, ybar (repeatable)")  # fmt: skip
    p.add_argument("--where", action="append", default=[], metavar="KEY=VALUE",
                   help="of a folder's records, keep those whose point has this value, e.g. "
                   "variant=task_pd, sample=3 (repeatable: all must hold)")  # fmt: skip
    p.add_argument("--norm", action="store_true", help="draw each vector signal's norm")
    p.add_argument("--out", default="plot.png", help="the figure file (.png, .pdf or .svg)")
    p.add_argument("--title", default="", help="the figure's title")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Find the records, check the signals, draw the figure (written aside, then renamed)."""
    from voltarm.analysis.signal_plots import plot_signals
    from voltarm.errors import ConfigError, RunDirectoryError
    from voltarm.studies.plot_sources import check_signals, find_records, parse_where

    out = Path(args.out)
    if out.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out {args.out!r}: give a file ending in {', '.join(FORMATS)}")
    if not out.parent.is_dir():
        raise RunDirectoryError(
            f"--out {args.out!r}: the folder {str(out.parent)!r} does not exist"
        )
    if out.is_dir():
        raise RunDirectoryError(f"--out {args.out!r} is a folder: give a file name")
    records = find_records(args.sources, parse_where(args.where))
    check_signals(records, args.signal)
    tmp = out.with_name(f".{out.stem}.partial{out.suffix}")
    try:
        plot_signals(records, args.signal, tmp, norm=args.norm, title=args.title)
        tmp.replace(out)
    finally:
        tmp.unlink(missing_ok=True)
    print(f"wrote {out} ({len(records)} records: {', '.join(args.signal)})")
    return 0
