"""``voltarm export RUN_DIR --html FILE``: a saved run as one self-contained playback page.

The page is written to a new file, or over an HTML file, in an existing folder; never onto a
file of the run's record. Written as the run's own ``playback.html``, it is recorded in the
run's ``summary.json`` as ``voltarm run`` records it.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from voltarm.commands.saved_run import add_playback_options, robot_of_run


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("export", help="write a self-contained playback HTML file of a saved run")
    add_playback_options(p)
    p.add_argument("--html", required=True, help="output file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the page; print its size, frames and moving links."""
    from voltarm.runs import load_run

    folder = Path(args.run_dir)
    result, summary = load_run(folder)
    html = check_html_target(Path(args.html), folder)
    robot = robot_of_run(folder, result, args.geometry)
    info = _export(args, folder, result, summary, robot, html)
    print(
        f"wrote {info.path} ({info.size_bytes / 1e6:.2f} MB, {info.frames} frames, "
        f"{info.link_tracks} moving links)"
    )
    if info.note:
        print(f"voltarm: note: {info.note}", file=sys.stderr)
    return 0


def _export(args: argparse.Namespace, folder: Path, result: Any, summary: Any, robot: Any,
            html: Path) -> Any:  # fmt: skip
    """Write the page (the run's own through :func:`voltarm.runs.write_products`); return what
    :func:`voltarm.viz.export_html` says of it."""
    import dataclasses

    from voltarm.errors import RunDirectoryError
    from voltarm.paths import resolved_or_none
    from voltarm.runs import PLAYBACK, SUMMARY, write_products
    from voltarm.viz import export_html

    infos: list[Any] = []

    def write(path: Path) -> None:
        try:
            infos.append(export_html(result, robot, path, fps=args.fps, speed=args.speed,
                                     geometry=args.geometry))  # fmt: skip
        except OSError as exc:
            reason = exc.strerror or str(exc)
            raise RunDirectoryError(f"--html {str(html)!r}: cannot write: {reason}") from exc

    if html.resolve() != resolved_or_none(folder / PLAYBACK):
        write(html)
        return infos[0]
    # the run's own: in its summary
    done = write_products(folder, summary if (folder / SUMMARY).is_file() else None,
                          {PLAYBACK: write})  # fmt: skip
    if not infos or done[PLAYBACK] != "written":
        raise RunDirectoryError(f"{html} not written: {done[PLAYBACK]}")
    return dataclasses.replace(infos[0], path=html)


def check_html_target(html: Path, folder: Path) -> Path:
    """Where ``export --html`` may write: a new or an HTML file in an existing folder, never
    onto the run's own record."""
    from voltarm.errors import RunDirectoryError
    from voltarm.paths import resolved, resolved_or_none
    from voltarm.runs import PLAYBACK, run_files

    if html.is_dir():
        raise RunDirectoryError(
            f"--html {str(html)!r} is a folder: give a file name ending in .html"
        )
    if not html.parent.is_dir():
        raise RunDirectoryError(
            f"--html {str(html)!r}: folder {str(html.parent)!r} does not exist (create it first)"
        )
    if not os.access(html.parent, os.W_OK | os.X_OK):
        raise RunDirectoryError(
            f"--html {str(html)!r}: folder {str(html.parent)!r} is not writable"
        )
    target = resolved(html, "--html", RunDirectoryError)
    own = target in run_files(folder) and target != resolved_or_none(folder / PLAYBACK)
    if own or (html.exists() and html.suffix.lower() not in (".html", ".htm")):
        raise RunDirectoryError(
            f"--html {str(html)!r} would overwrite {'a file of the run' if own else 'a file'} "
            "that is not a playback page: give a new file name ending in .html"
        )
    return html
