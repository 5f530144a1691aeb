"""``voltarm figures RUN_DIR``: write a run folder's figures (again) from its ``results.npz``.

For a run whose figures were never written (``--no-figures``, a run killed while writing them, an
``-incomplete`` run recovered from its stream: ``summary.json`` says ``"pending"``), or to draw
them anew. They are written aside and renamed into place, and ``summary.json`` records them.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("figures", help="write a saved run's figures from its results.npz")
    p.add_argument("run_dir", help="a run folder written by `voltarm run`")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the figures; print where."""
    from voltarm.analysis.plots import write_figures
    from voltarm.errors import RunDirectoryError
    from voltarm.runs import FIGURES, SUMMARY, load_run, write_products

    folder = Path(args.run_dir)
    result, summary = load_run(folder)
    if len(result) == 0:
        raise RunDirectoryError(f"run folder {str(folder)!r} has no recorded tick to draw")
    made: list[Path] = []

    def figures(path: Path) -> None:
        made.extend(write_figures(result, path))

    has_summary = (folder / SUMMARY).is_file()
    done = write_products(folder, summary if has_summary else None, {FIGURES: figures})
    if done[FIGURES] != "written":
        raise RunDirectoryError(f"figures of {str(folder)!r} not written: {done[FIGURES]}")
    print(f"wrote {len(made)} figures into {folder / FIGURES}")
    return 0
