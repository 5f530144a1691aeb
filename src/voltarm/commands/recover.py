"""``voltarm recover [DIR]``: put in place what killed runs left in a folder of runs.

Every command that writes into a folder of runs does this first; this command does it alone
and says what it did (see :mod:`voltarm.recovery`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser(
        "recover", help="keep what runs killed mid-way left in a folder of runs (as -incomplete)"
    )
    p.add_argument("dir", nargs="?", default="runs", help="the folder of runs (default: runs)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Recover or remove the orphan partial folders; print each."""
    from voltarm.errors import RunDirectoryError
    from voltarm.recovery import recover_orphans

    parent = Path(args.dir)
    if not parent.is_dir():
        raise RunDirectoryError(f"{str(parent)!r} is not a folder")
    found = recover_orphans(parent)
    for orphan, kept in found:
        if kept is None:
            print(f"removed {orphan.name}: the run was killed before any of its record was kept")
        else:
            print(f"kept {kept}")
    if not found:
        print(f"nothing to recover in {parent}")
    return 0
