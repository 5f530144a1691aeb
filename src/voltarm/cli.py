"""The ``voltarm`` command line: a thin parser over one module per command
(:mod:`voltarm.commands`, each with ``add_parser`` and ``run``).

Every error voltarm raises on purpose is printed in one or two lines, without a traceback, and the
command exits with status 2 (input refused before the run, or a run stopped early). A run that
finished its horizon but went unstable (status ``diverged``), ``voltarm check`` predicting an
unstable loop, and ``voltarm run --strict`` refusing one exit with status 3; Ctrl-C or SIGTERM
with status 130.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from voltarm.capture import quiet_numerics
from voltarm.cli_args import EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_REFUSED, OneLineParser
from voltarm.commands import (
    check,
    compare,
    export,
    figures,
    info,
    play,
    plot,
    recover,
    robots,
    run,
    size,
    sweep,
    tune,
    warmup,
)
from voltarm.errors import UnstableLoopError, VoltarmError

#: The sub-commands, in the order ``voltarm --help`` lists them.
COMMANDS = (
    info,
    compare,
    sweep,
    tune,
    robots,
    run,
    figures,
    plot,
    recover,
    warmup,
    check,
    size,
    play,
    export,
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``voltarm`` command."""
    parser = OneLineParser(
        prog="voltarm",
        description="Simulate and control electrically driven robot manipulators.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


#: Set for the command's process (and the workers it starts) unless the user set them: OpenBLAS
#: (numpy's and scipy's) on one thread. voltarm's matrices are small; with a second thread,
#: OpenBLAS wakes it for the larger products (the path's size, the check) and it then
#: busy-waits: 0.5 s of CPU in a run of 1.3 s, taken from whatever else the machine runs.
#: The results are the same to the bit.
BLAS_THREADS = {"OPENBLAS_NUM_THREADS": "1"}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``voltarm`` console script."""
    import os

    from voltarm.interrupts import install

    for name, value in BLAS_THREADS.items():  # before numpy is imported
        os.environ.setdefault(name, value)

    parser = build_parser()
    args = parser.parse_args(argv)
    restore = install()  # Ctrl-C and SIGTERM: KeyboardInterrupt, held while a record is placed
    try:
        with quiet_numerics():  # voltarm says what numpy's warnings lead to, in its words
            return int(args.func(args))
    except UnstableLoopError as exc:
        print(f"voltarm: error: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except VoltarmError as exc:
        print(f"voltarm: error: {exc}", file=sys.stderr)
        return EXIT_REFUSED
    except KeyboardInterrupt:
        print("voltarm: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        restore()


def console() -> None:
    """The ``voltarm`` console script (and ``python -m voltarm.cli``): :func:`main` in a
    process of its own, which then ends at once.

    The output is flushed and the exit handlers run (the live view's server is stopped there,
    temporary folders removed, logs flushed); then, unless a thread is still working, the
    process ends without Python's teardown of its modules, object by object (numba's compiled
    code, Pinocchio, numpy, scipy): 0.2 s of a warm run of 1.5 s, which frees only memory the
    ending process gives back anyway.
    """
    import atexit
    import os
    import threading

    status = main()
    others = [t for t in threading.enumerate() if t is not threading.main_thread()]
    if any(not t.daemon for t in others):
        sys.exit(status)  # Python joins them first
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except OSError:  # a closed pipe: Python's own exit says so
        sys.exit(status)
    os._exit(status)


if __name__ == "__main__":
    console()
