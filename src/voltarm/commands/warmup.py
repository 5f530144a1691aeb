"""``voltarm warmup [CONFIG]``: compile the simulation kernels now, once per machine and voltarm
version (the first run does it otherwise; :mod:`voltarm.warmup`)."""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser(
        "warmup", help="compile the simulation kernels now (the first run does it otherwise)"
    )
    p.add_argument("config", nargs="?", help="experiment YAML (default: a small built-in one)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compile (or load) every kernel; print how long it took."""
    from voltarm.warmup import warmup

    seconds = warmup(args.config)
    print(f"kernels ready in {seconds:.1f} s; runs load them from the cache from now on")
    return 0
