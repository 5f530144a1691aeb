"""The points of a sweep, counted and indexed without building them.

A grid of ``k`` keys is the Cartesian product of their value lists, in the order of
``itertools.product`` (the last key varies fastest). :class:`GridPoints` counts it as the
product of the lengths and makes point ``i`` from ``i``'s mixed-radix digits, so a spec of 3 x
1000 values (10^9 points, 27 kB) is counted, and refused, in microseconds instead of being built
(it reached 12 GB in 90 s). :class:`RandomPoints` holds a seeded uniform sample as one array, the
same numbers a loop of ``rng.uniform(low, high)`` per key and point draws.

:data:`MAX_POINTS` bounds both.
"""

from __future__ import annotations

import itertools
import math
from abc import abstractmethod
from collections.abc import Iterator, Mapping, Sequence
from typing import Any, overload

import numpy as np

#: The most points a sweep may have. Each point is a run of its own (0.1 s to minutes) and a
#: file in ``points/``, and the table and figures are made from every point's record in memory
#: (a few kB each): a million points is days of a 12-core machine and a few GB.
MAX_POINTS = 1_000_000


class LazyPoints(Sequence[dict[str, Any]]):
    """A sequence of points made on demand: a subclass sets ``_len`` and makes point ``i``
    (``0 <= i < len``) in :meth:`_point`; slices, negative indices and the bounds are here."""

    _len: int
    #: What a point is called in the message of an index out of range.
    _what = "point"

    def __len__(self) -> int:
        return self._len

    @overload
    def __getitem__(self, index: int) -> dict[str, Any]: ...

    @overload
    def __getitem__(self, index: slice) -> list[dict[str, Any]]: ...

    def __getitem__(self, index: int | slice) -> dict[str, Any] | list[dict[str, Any]]:
        if isinstance(index, slice):
            return [self._point(i) for i in range(*index.indices(self._len))]
        if index < 0:
            index += self._len
        if not 0 <= index < self._len:
            raise IndexError(f"{self._what} {index} of {self._len}")
        return self._point(index)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for i in range(self._len):
            yield self._point(i)

    @abstractmethod
    def _point(self, index: int) -> dict[str, Any]:
        """Point ``index``, ``0 <= index < len``."""


class GridPoints(LazyPoints):
    """Every combination of a grid's values, as a lazy sequence of ``{key: value}``.

    Args:
        grid: Key -> its values (each list non-empty).
    """

    def __init__(self, grid: Mapping[str, Sequence[Any]]) -> None:
        self.keys = list(grid)
        self.values = [list(v) for v in grid.values()]
        self._len = math.prod(len(v) for v in self.values)

    _what = "point of a grid of"

    def _point(self, index: int) -> dict[str, Any]:
        digits: list[Any] = []
        for values in reversed(self.values):  # the last key varies fastest
            index, digit = divmod(index, len(values))
            digits.append(values[digit])
        return dict(zip(self.keys, reversed(digits), strict=True))

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for combo in itertools.product(*self.values):
            yield dict(zip(self.keys, combo, strict=True))


class RandomPoints(LazyPoints):
    """A seeded uniform sample of ``samples`` points in ``ranges`` (key -> ``(low, high)``):
    the numbers of ``rng.uniform(low, high)`` drawn key by key, point by point."""

    def __init__(self, samples: int, seed: int, ranges: Mapping[str, tuple[float, float]]) -> None:
        self.keys = list(ranges)
        low = np.array([ranges[k][0] for k in self.keys], dtype=float)
        high = np.array([ranges[k][1] for k in self.keys], dtype=float)
        unit = np.random.default_rng(seed).random((samples, len(self.keys)))
        self._values = low + (high - low) * unit
        self._len = int(self._values.shape[0])

    def _point(self, index: int) -> dict[str, Any]:
        row = self._values[index]
        return {k: float(v) for k, v in zip(self.keys, row, strict=True)}


def grid_size(grid: Mapping[str, Sequence[Any]]) -> int:
    """The number of points of a grid (the product of its lists' lengths)."""
    return math.prod(len(v) for v in grid.values())


class ProductPoints(LazyPoints):
    """Every combination of a point of each part, merged into one ``{key: value}``.

    The first part varies slowest (a Monte Carlo study's samples go first, so that a study
    stopped half-way has run every variant on the same first samples); the merged point takes
    the parts' keys in the order of ``columns`` (indices into ``parts``; default: theirs).

    Args:
        parts: Sequences of points (each non-empty).
        columns: The order of the parts in a merged point.
    """

    def __init__(
        self, parts: Sequence[Sequence[dict[str, Any]]], columns: Sequence[int] | None = None
    ) -> None:
        self.parts = list(parts)
        self.columns = list(range(len(parts))) if columns is None else list(columns)
        self._len = math.prod(len(p) for p in self.parts)

    def _point(self, index: int) -> dict[str, Any]:
        chosen: list[dict[str, Any]] = []
        for part in reversed(self.parts):  # the last part varies fastest
            index, digit = divmod(index, len(part))
            chosen.append(part[digit])
        chosen.reverse()
        out: dict[str, Any] = {}
        for c in self.columns:
            out.update(chosen[c])
        return out
