"""The record a study keeps of each point: its signals at every k-th tick, bounded in size.

A sweep's (or Monte Carlo study's) point keeps, beside its metrics ``points/<id>.json``, the
signals of its run as ``points/<id>.npz`` (a :class:`~voltarm.sim.SimResult` file, as a run's
``results.npz``; ``voltarm plot`` overlays them). The metrics are computed from the run's full
record first; only what is kept is thinned: every ``record_every``-th row (the spec's key,
default :data:`DEFAULT_EVERY`; 0 keeps none), and never more than :data:`MAX_ROWS` rows (a
longer run is thinned further), so a point's file stays under about ``MAX_ROWS`` times the
bytes of one row (0.6 kB for the SCARA) whatever the duration. The record's ``record_every``
metadata says the stride kept, as a run's does, so its times and periods stay right.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the spec reads the constants without loading the loop
    from voltarm.sim.result import SimResult

#: A study point's record keeps every this many-th tick by default (12 s at 1 ms: 240 rows,
#: about 100 kB for the SCARA).
DEFAULT_EVERY = 50
#: The most rows a study point's record keeps.
MAX_ROWS = 1000


def stride(rows: int, every: int) -> int:
    """The stride that keeps every ``every``-th row and at most :data:`MAX_ROWS` of ``rows``."""
    return max(1, every, math.ceil(rows / MAX_ROWS))


def thinned(result: SimResult, every: int) -> SimResult:
    """``result`` with every :func:`stride`-th row (the first row kept, the final state as it
    was), its metadata's ``record_every`` multiplied by that stride."""
    from voltarm.sim.result import SimResult

    k = stride(len(result), every)
    if k == 1:
        return result
    meta = dict(result.meta)
    meta["record_every"] = int(meta.get("record_every", 1)) * k
    signals = {name: array[::k].copy() for name, array in result.signals.items()}
    return SimResult(result.t[::k].copy(), signals, result.final_state, meta)


def record_path(points_dir: Path, pid: str) -> Path:
    """Where point ``pid``'s record is kept."""
    return points_dir / f"{pid}.npz"


def write_record(points_dir: Path, pid: str, result: SimResult) -> Path:
    """Point ``pid``'s record, written aside and renamed into place."""
    target = record_path(points_dir, pid)
    tmp = target.with_name(target.stem + ".partial.npz")
    result.save(tmp)
    tmp.replace(target)
    return target
