"""``voltarm play RUN_DIR``: a saved run on a meshcat server, looping until stopped."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path
from typing import Any

from voltarm.cli_args import HOST_HELP, at_least
from voltarm.commands.saved_run import add_playback_options, robot_of_run
from voltarm.listen import announce_host


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("play", help="play a saved run on a meshcat server, looping until stopped")
    add_playback_options(p)
    p.add_argument("--loops", type=at_least(0, " (0: forever)"), default=0,
                   help="number of loops (0: forever)")  # fmt: skip
    p.add_argument("--host", default="127.0.0.1", help=HOST_HELP)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Start the server, print its address and play until the loops are done or Ctrl-C."""
    from voltarm.runs import load_run
    from voltarm.viz import play, start_server

    announce_host(args.host)
    folder = Path(args.run_dir)
    result, _ = load_run(folder)
    robot = robot_of_run(folder, result, args.geometry)
    vis = start_server(args.host)
    print(f"meshcat: {vis.url()}  (Ctrl-C to stop)", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        play(result, robot, vis, speed=args.speed, fps=args.fps, loops=args.loops,
             geometry=args.geometry)  # fmt: skip
    return 0
