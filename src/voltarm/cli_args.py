"""Command-line values checked as they are parsed, and argparse errors in one line.

:class:`OneLineParser` prints an argparse refusal as ``voltarm tune: error: argument --trials:
must be at least 1, got 0 (see voltarm tune --help)``, not after the usage block (ten lines for
``tune``). The type functions refuse a value in the same one line.
"""

from __future__ import annotations

import argparse
import math
from typing import NoReturn

from voltarm.errors import ConfigError

#: Seeds of the TPE sampler are below this (numpy's RandomState takes 32-bit seeds).
SEED_END = 2**32


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser whose errors are one line: the message and where the usage is."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def seed_number(text: str) -> int:
    """A seed of the TPE sampler (argparse type): a whole number in [0, 2^32)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if not 0 <= value < SEED_END:
        raise argparse.ArgumentTypeError(f"must be from 0 to {SEED_END - 1}, got {text}")
    return value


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
