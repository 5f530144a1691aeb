"""Push every numeric key of an experiment to hostile values and check the command line's
contract on each (issue 18): exit 0, 2 or 3, at most 4 stderr lines all of voltarm's own, no
traceback, no case longer than a few seconds, within a 3 GB address space.

Every numeric leaf of the resolved experiment (defaults included) and every motor parameter is
set in turn, with ``--set``, to 0, tiny, huge, negative, a billion, a wrong-length list, an empty
list, a word, a boolean, a mapping and a nested list; each case runs ``voltarm check`` (or
``run``) in this process on a 10 ms experiment. Extra ``--set`` assignments after the command
select a variant (another trajectory type, disturbances, a non-ideal sensor)::

    python bench/probe_values.py configs/scara_sim1.yaml check
    python bench/probe_values.py configs/scara_sim1.yaml run \\
        'disturbance=[{type: sine, amplitude: 1.0, frequency: 50.0}]'

Prints each case that breaks the contract, then the number of cases.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import resource
import sys
import tempfile
import time
from collections.abc import Iterator
from typing import Any

from voltarm.actuators.dc_motor import PARAMETERS
from voltarm.cli import main
from voltarm.config import load_config
from voltarm.experiment import Experiment

VALUES = ["0", "1.0e-300", "1.0e+300", "1.0e+308", "-1", "1000000000", "1.0e+30", "[1.0, 2.0]",
          "[]", "x", "true", "{}", "[[1]]", "{a: 1}", "{1: 2}"]  # fmt: skip
BASE = ["duration=0.01", "outputs.figures=false", "outputs.playback=false",
        "monitor.path_samples=20"]  # fmt: skip


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _leaves(node: Any, prefix: tuple[str, ...] = ()) -> Iterator[str]:
    """The dotted keys of every number and list of numbers."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, (*prefix, str(key)))
    elif _number(node) or (isinstance(node, list) and node and all(map(_number, node))):
        yield ".".join(prefix)
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _leaves(value, (*prefix, str(i)))


def _case(args: list[str]) -> tuple[Any, list[str], float]:
    err = io.StringIO()
    start = time.monotonic()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc: Any = main(args)
    except SystemExit as exc:
        rc = exc.code
    except BaseException as exc:
        rc = f"{type(exc).__name__}: {str(exc)[:150]}"
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    return rc, lines, time.monotonic() - start


def main_probe() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config")
    parser.add_argument("command", choices=("check", "run"), nargs="?", default="check")
    parser.add_argument("sets", nargs="*", help="KEY=VALUE of the variant probed")
    args = parser.parse_args()
    resource.setrlimit(resource.RLIMIT_AS, (3_000_000_000, 3_000_000_000))
    base = [*BASE, *args.sets]
    resolved = Experiment.build(load_config(args.config, base)).resolved_config()
    keys = [*_leaves(resolved), *(f"motors.{p}" for p in PARAMETERS)]
    out = tempfile.mkdtemp(prefix="voltarm-probe-")
    cases = bad = 0
    for key in keys:
        if key == "duration" and args.command == "run":
            continue
        for value in VALUES:
            cases += 1
            argv = [args.command, args.config, *(a for s in base for a in ("--set", s))]
            argv += ["--set", f"{key}={value}"]
            if args.command == "run":
                argv += ["--out", out, "--quiet"]
            rc, lines, seconds = _case(argv)
            foreign = [line for line in lines if not line.startswith("voltarm")]
            if rc not in (0, 2, 3) or len(lines) > 4 or foreign or seconds > 5:
                bad += 1
                print(f"BAD {key}={value}: exit {rc}, {seconds:.1f} s, {lines[:2]}", flush=True)
    print(f"{cases} cases, {bad} broke the contract (run folders in {out})")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main_probe())
