"""``voltarm figures RUN_DIR``: write a run folder's figures (again) from its ``results.npz``.

For a run whose figures were never written (``--no-figures``, a run killed while writing them, an
``-incomplete`` run recovered from its stream: ``summary.json`` says ``"pending"``), or to draw
them anew in another format or style. The style is the run's own (``outputs.figure_format``,
``figure_titles`` and ``error_axis`` of its ``config.yaml``; the defaults for a run without
them), and the options override it. They are written aside and renamed into place (the folder
then holds the figures in the formats asked, and no others), and ``summary.json`` records them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

#: The keys of ``outputs`` that say how the figures are drawn.
STYLE_KEYS = ("figure_format", "figure_titles", "error_axis")


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("figures", help="write a saved run's figures from its results.npz")
    p.add_argument("run_dir", help="a run folder written by `voltarm run`")
    p.add_argument("--format", dest="formats", action="append", choices=("png", "pdf", "svg"),
                   help="file format (repeat for several; default: the run's "
                        "outputs.figure_format)")  # fmt: skip
    p.add_argument(
        "--titles",
        choices=("plain", "run", "none"),
        help="titles: plain, with the run's name, or none (default: the run's)",
    )
    p.add_argument(
        "--error-axis",
        choices=("linear", "log"),
        help="the error figures' axis (default: the run's outputs.error_axis)",
    )
    p.set_defaults(func=run)


def style_of(outputs: Any, formats: list[str] | None = None, titles: Any = None,
             error_axis: Any = None) -> Any:  # fmt: skip
    """The :class:`~voltarm.analysis.figures.FigureStyle` of an ``outputs`` section, with the
    values given here in place of its own."""
    from voltarm.analysis.figures import FigureStyle

    return FigureStyle(
        formats=tuple(dict.fromkeys(formats)) if formats else outputs.figure_formats(),
        titles=titles or outputs.figure_titles,
        error_axis=error_axis or outputs.error_axis,
    )


def saved_outputs(folder: Path) -> Any:
    """The figure keys of the run's ``config.yaml`` as an ``outputs`` section (the defaults
    where it has none); a ``config.yaml`` that cannot be read or whose keys are not valid
    gives the defaults, with a note."""
    from pydantic import ValidationError

    from voltarm.config.schema import OutputsSection
    from voltarm.errors import VoltarmError
    from voltarm.runs import CONFIG
    from voltarm.safe_yaml import load_yaml
    from voltarm.validation import read_text

    path = folder / CONFIG
    if not path.is_file():
        return OutputsSection()
    try:
        raw = load_yaml(read_text(path, "run config"), str(path))
        outputs = raw.get("outputs") if isinstance(raw, dict) else None
        given = {k: outputs[k] for k in STYLE_KEYS if k in outputs} if isinstance(
            outputs, dict) else {}  # fmt: skip
        return OutputsSection.model_validate(given)
    except (VoltarmError, ValidationError, OSError) as exc:
        reason = " ".join(str(exc).split())[:160]
        print(f"voltarm: note: the figures' style of {str(path)!r} is not readable, the "
              f"defaults are used ({reason})", file=sys.stderr)  # fmt: skip
        return OutputsSection()


def run(args: argparse.Namespace) -> int:
    """Write the figures; print where."""
    from voltarm.analysis.figures import write_figures
    from voltarm.errors import RunDirectoryError
    from voltarm.runs import FIGURES, SUMMARY, load_run, write_products

    folder = Path(args.run_dir)
    result, summary = load_run(folder)
    if len(result) == 0:
        raise RunDirectoryError(f"run folder {str(folder)!r} has no recorded tick to draw")
    style = style_of(saved_outputs(folder), args.formats, args.titles, args.error_axis)
    made: list[Path] = []

    def figures(path: Path) -> None:
        made.extend(write_figures(result, path, style))

    has_summary = (folder / SUMMARY).is_file()
    done = write_products(folder, summary if has_summary else None, {FIGURES: figures})
    if done[FIGURES] != "written":
        raise RunDirectoryError(f"figures of {str(folder)!r} not written: {done[FIGURES]}")
    count = len(made) // len(style.formats)
    print(f"wrote {count} figures ({', '.join(style.formats)}) into {folder / FIGURES}")
    return 0
