"""Command-line values checked as they are parsed, argparse errors in one line, exit statuses.

:class:`OneLineParser` prints an argparse refusal as ``voltarm tune: error: argument --trials:
must be at least 1, got 0 (see voltarm tune --help)``, not after the usage block (ten lines for
``tune``). The type functions refuse a value in the same one line.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import NoReturn

from voltarm.errors import ConfigError

#: Exit status of an input refused or a run stopped early (every :class:`VoltarmError`).
EXIT_REFUSED = 2
#: Exit status of a run that diverged, or of a loop predicted unstable.
EXIT_DIVERGED = 3
#: Exit status of a command stopped by Ctrl-C or SIGTERM.
EXIT_INTERRUPTED = 130

#: Seeds of the TPE sampler are below this (numpy's RandomState takes 32-bit seeds).
SEED_END = 2**32
#: Trials the tuner asks of its sampler at a time, by default (``voltarm tune --batch``).
TUNE_BATCH = 4

#: The ``--host`` help of the commands that start a meshcat server.
HOST_HELP = (
    "address meshcat's page listens on (default 127.0.0.1: this machine only; an address of "
    "this machine opens it to that network, and exactly 0.0.0.0 or :: to every interface)"
)


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser whose errors are one line: the message and where the usage is."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_REFUSED, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_set(parser: argparse.ArgumentParser, what: str) -> None:
    """The ``--set KEY.PATH=VALUE`` option of the commands that read an experiment."""
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY.PATH=VALUE",
        help=f"{what}; a path value (robot.urdf, motors, ...) is relative to the config file",
    )  # fmt: skip


def seed_number(text: str) -> int:
    """A seed of the TPE sampler (argparse type): a whole number in [0, 2^32)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if not 0 <= value < SEED_END:
        raise argparse.ArgumentTypeError(f"must be from 0 to {SEED_END - 1}, got {text}")
    return value


def at_least(low: int, meaning: str = "") -> Callable[[str], int]:
    """An argparse type: a whole number of at least ``low`` (``meaning`` says what ``low``
    means, e.g. ``" (0: forever)"``)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}{meaning}, got {text}")
        return value

    return parse


#: An argparse type: a whole number of at least 1 (trials, workers).
count = at_least(1)


def positive_number(text: str) -> float:
    """An argparse type: a finite number > 0."""
    value = _number(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def non_negative_number(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    value = _number(text)
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None


def finite_number(text: str, what: str) -> float:
    """A finite number from the command line, or a one-line :class:`ConfigError` naming
    ``what`` (``--lock joint4``, ``--q``)."""
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ConfigError(f"{what}: {text!r} is not a finite number")
    return value


def assignments(items: list[str], what: str) -> dict[str, str]:
    """``NAME=VALUE`` items (``--lock joint4=0``) as a mapping, or a one-line
    :class:`ConfigError` naming the option ``what``."""
    out: dict[str, str] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"{what} {item!r} is not of the form NAME=VALUE")
        key, value = item.split("=", 1)
        out[key.strip()] = value.strip()
    return out
