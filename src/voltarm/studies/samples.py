"""The drawn points of a Monte Carlo study: ``n`` samples of named distributions, reproducible
from a seed.

Every sample is one row of a unit hypercube ``u`` in ``[0, 1)^d`` (one column per key), drawn
by numpy's :class:`~numpy.random.Generator` (``method: random``, PCG64 seeded with ``seed``) or
as a scrambled Sobol' sequence (``method: sobol``, :class:`scipy.stats.qmc.Sobol` seeded with
``seed``), then carried to each key's distribution by its inverse distribution function:

- ``uniform: [lo, hi]``: ``lo + (hi - lo) u``;
- ``loguniform: [lo, hi]`` (``0 < lo < hi``): ``exp(ln lo + (ln hi - ln lo) u)``;
- ``normal: [mean, sd]``: ``mean + sd * Phi^-1(u)`` (u kept inside ``(0, 1)``: no infinite
  draw);
- ``choice: [a, b, ...]``: the value of index ``floor(k u)`` (each equally likely).

Both draws are prefix-stable: the first ``n`` samples of a study of ``N > n`` are the same
numbers, so a study resumed with a larger ``n`` keeps the points it ran. A Sobol' sample is
balanced (each dyadic box of the hypercube holds its share) at a power of two; the sweep warns
at another ``n``.

This module knows nothing of arms (it stands in the plumbing layer with
:mod:`voltarm.studies.points`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np

from voltarm.studies.points import LazyPoints

#: The distributions a key may be drawn from, and what their two numbers or list are.
DISTRIBUTIONS: dict[str, str] = {
    "uniform": "[lo, hi] with lo < hi",
    "normal": "[mean, sd] with sd > 0",
    "loguniform": "[lo, hi] with 0 < lo < hi",
    "choice": "[value, ...], at least one value",
}
#: How the unit hypercube is drawn.
Method = Literal["random", "sobol"]
#: The column of a drawn point that holds its sample's index.
SAMPLE = "sample"
#: The smallest and largest unit value a normal draw takes (no infinite draw from u = 0).
_U_MIN = 2.0**-53
_U_MAX = 1.0 - 2.0**-53


def unit_sample(n: int, d: int, seed: int, method: Method) -> np.ndarray:
    """``n`` points of the unit hypercube ``[0, 1)^d``, shape ``(n, d)``.

    Args:
        n: Samples (>= 1).
        d: Dimensions (>= 1).
        seed: The seed of the generator or of the Sobol' scrambling (>= 0).
        method: ``random`` (numpy's PCG64 ``Generator.random``) or ``sobol`` (scrambled
            Sobol', the first ``n`` points of the sequence).
    """
    if method == "random":
        return np.random.default_rng(seed).random((n, d))
    from scipy.stats import qmc

    sobol = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed))
    # The first n points of 2^m: the same numbers random(n) gives, without its warning at an n
    # that is not a power of two (the sweep gives its own).
    return sobol.random_base2(max(0, math.ceil(math.log2(n))))[:n]


def transform(kind: str, args: Sequence[Any], u: np.ndarray) -> list[Any]:
    """The values of distribution ``kind`` with ``args`` at the unit values ``u`` (inverse
    transform, see the module's docstring)."""
    if kind == "choice":
        index = np.minimum((u * len(args)).astype(np.int64), len(args) - 1)
        return [args[int(i)] for i in index]
    a, b = float(args[0]), float(args[1])
    if kind == "uniform":
        values = a + (b - a) * u
    elif kind == "loguniform":
        values = np.exp(math.log(a) + (math.log(b) - math.log(a)) * u)
    elif kind == "normal":
        from scipy.special import ndtri

        values = a + b * ndtri(np.clip(u, _U_MIN, _U_MAX))
    else:
        raise ValueError(f"unknown distribution {kind!r}; valid: {', '.join(DISTRIBUTIONS)}")
    return [float(v) for v in values]


class SamplePoints(LazyPoints):
    """``n`` drawn points as a sequence of ``{"sample": i, key: value, ...}``.

    Args:
        n: Samples.
        seed: Seed of the draw.
        method: ``random`` or ``sobol``.
        keys: Key -> ``(distribution, args)``; the draw's columns go to the keys in the order
            of their names, so that the order they are written in does not change the draw.
    """

    def __init__(
        self, n: int, seed: int, method: Method, keys: Mapping[str, tuple[str, Sequence[Any]]]
    ) -> None:
        self.keys = list(keys)
        unit = unit_sample(n, len(self.keys), seed, method)
        # column j of the draw is the j-th key by name: the same draw whatever their order
        column = {k: j for j, k in enumerate(sorted(self.keys))}
        self._columns = [transform(*keys[k], unit[:, column[k]]) for k in self.keys]
        self._len = n

    _what = "sample"

    def _point(self, index: int) -> dict[str, Any]:
        row = {k: col[index] for k, col in zip(self.keys, self._columns, strict=True)}
        return {SAMPLE: index, **row}
