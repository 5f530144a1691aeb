"""The record streamed to disk while a run goes, so that ``kill -9`` keeps what was computed.

:class:`SegmentStream` is the ``on_segment`` callback of :func:`voltarm.sim.simulate`: after each
segment it is handed the segment's rows of the record, and about once a second of wall time
(:data:`FLUSH_EVERY_S`, or longer after a slow write: at most about 5 % of the run's time)
it writes the rows gathered since the last write into one chunked zarr
array per signal in a ``stream/`` folder of the run's partial folder, then notes how many rows
are on disk in ``stream/progress.json`` (replaced atomically, after the rows). The rows of the
last segment are not written: the whole record follows at once, with the interrupts held.

Why zarr: every chunk is a file of its own, written aside and renamed into place, and the arrays
are sized for the whole run up front, so a write never rewrites metadata. A process killed in
the middle of a write leaves at most that chunk's temporary file; every row counted in
``progress.json`` stays readable. (A single HDF5 file killed mid-flush can be left unreadable
whole, and is locked against reopening until ``h5clear``.) Writing costs the record's bytes once,
uncompressed (about 0.1 s for 60 000 rows of Simulation 1); zarr is imported only at the first
write, a second or more into a run, so a short run pays nothing.

:func:`read_stream` turns such a folder back into a :class:`~voltarm.sim.SimResult` of the rows
on disk, with status ``incomplete``.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from voltarm.interrupts import held
from voltarm.sim.result import SimResult

FloatArray = np.ndarray

STREAM = "stream"
PROGRESS = "progress.json"
INFO = "info.json"
#: Wall time between two writes [s].
FLUSH_EVERY_S = 1.0
#: The next write waits at least this many times as long as the last one took.
MAX_COST_RATIO = 20.0
#: RK4 steps per segment of a streamed run (about 0.2 s on the SCARA): a write can happen only
#: at a segment's end.
SEGMENT_WORK = 40_000
#: Bytes per chunk file (rows per chunk follow from a signal's width).
CHUNK_BYTES = 4 << 20


def segment_ticks(substeps: int) -> int:
    """Ticks per segment of a streamed run."""
    return max(1000, SEGMENT_WORK // max(1, int(substeps)))


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(dict(data), default=str))
    os.replace(tmp, path)


def _zarr_major() -> int:
    import zarr

    return int(str(zarr.__version__).split(".")[0])


def _create_array(path: Path, shape: tuple[int, ...], dtype: Any) -> Any:
    import zarr

    width = int(np.prod(shape[1:])) if len(shape) > 1 else 1
    rows = max(1, min(shape[0], CHUNK_BYTES // (8 * max(1, width))))
    chunks = (rows, *shape[1:])
    fill = math.nan if np.issubdtype(dtype, np.floating) else 0
    if _zarr_major() >= 3:
        return zarr.create_array(store=str(path), shape=shape, chunks=chunks, dtype=dtype,
                                 fill_value=fill, compressors=None, overwrite=True)  # fmt: skip
    return zarr.open_array(str(path), mode="w", shape=shape, chunks=chunks, dtype=dtype,
                           fill_value=fill, compressor=None)  # fmt: skip


class SegmentStream:
    """Writes a run's record to ``<folder>/stream/`` as the simulation goes.

    Args:
        folder: The run's partial folder.
        info: What a recovery needs besides the rows (written at once to ``stream/info.json``).
        on_last: Called when the last segment's rows arrive (the interrupts are held from there).
        flush_every_s: Wall time between writes [s].
        max_cost_ratio: The next write waits at least this many times what the last took.
    """

    def __init__(
        self,
        folder: Path,
        info: Mapping[str, Any],
        on_last: Callable[[], None] | None = None,
        flush_every_s: float = FLUSH_EVERY_S,
        max_cost_ratio: float = MAX_COST_RATIO,
    ) -> None:
        self.root = folder / STREAM
        self.root.mkdir(exist_ok=True)
        _write_json(self.root / INFO, info)
        self.on_last = on_last
        self.flush_every_s = flush_every_s
        self.max_cost_ratio = max_cost_ratio
        self.pending: list[tuple[int, Mapping[str, FloatArray]]] = []
        self.arrays: dict[str, Any] = {}
        self.rows_written = 0
        self.writes = 0
        self.meta: dict[str, Any] = {}
        #: Why streaming stopped (a full disk, ...), or None: the run goes on regardless.
        self.failed: str | None = None
        self.start = self.last = time.monotonic()
        #: Wall time until the next write: at least ``flush_every_s``, and 20 times what the
        #: last write took, so that writing costs at most about 5 % of the run.
        self.gap = flush_every_s

    def __call__(
        self, first_row: int, rows: Mapping[str, FloatArray], meta: Mapping[str, Any]
    ) -> None:
        """The ``on_segment`` callback: the segment's rows ``first_row ..`` of every signal."""
        if not self.meta:
            self.meta = dict(meta)
        planned = -(-int(meta["ticks_planned"]) // max(1, int(meta.get("record_every", 1))))
        count = len(next(iter(rows.values()))) if rows else 0
        if first_row + count >= planned:
            if self.on_last is not None:
                self.on_last()
            return
        if count and self.failed is None:
            self.pending.append((first_row, rows))
        if self.failed is None and time.monotonic() - self.last >= self.gap:
            # Ctrl-C and SIGTERM wait for the write (zarr's I/O loop must not see them) and act
            # right after it, here in the loop (the run is then kept as -failed)
            with held():
                try:
                    self.flush()
                except Exception as exc:  # the stream is a safeguard: it never stops the run
                    self.failed = f"{type(exc).__name__}: {exc}".splitlines()[0][:200]
                    self.pending.clear()

    def flush(self) -> None:
        """Write the rows gathered since the last write, then count them in ``progress.json``."""
        if not self.pending:
            return
        began = time.monotonic()
        first = self.pending[0][0]
        names = list(self.pending[0][1])
        data = {n: np.concatenate([np.asarray(r[n]) for _, r in self.pending]) for n in names}
        end = first + len(data[names[0]])
        if not self.arrays:
            _write_json(self.root / "meta.json", self.meta)
            planned = -(-int(self.meta["ticks_planned"]) // int(self.meta.get("record_every", 1)))
            for name, arr in data.items():
                self.arrays[name] = _create_array(
                    self.root / name, (planned, *arr.shape[1:]), arr.dtype
                )
        for name, arr in data.items():
            self.arrays[name][first:end] = arr
        self.rows_written = end
        self.writes += 1
        self.pending.clear()
        self.last = time.monotonic()
        self.gap = max(self.flush_every_s, self.max_cost_ratio * (self.last - began))
        _write_json(self.root / PROGRESS,
                    {"rows": end, "wall_time_s": self.last - self.start,
                     "signals": names})  # fmt: skip


def rows_on_disk(folder: Path) -> int:
    """Rows counted in a partial folder's ``stream/progress.json`` (0 if none)."""
    try:
        progress = json.loads((folder / STREAM / PROGRESS).read_text())
        return max(0, int(progress["rows"]))
    except (OSError, ValueError, KeyError, TypeError, RecursionError, OverflowError):
        return 0


def read_info(folder: Path) -> dict[str, Any]:
    """``stream/info.json`` of a partial folder ({} if missing or damaged)."""
    try:
        info = json.loads((folder / STREAM / INFO).read_text())
    except (OSError, ValueError, RecursionError):
        return {}
    return info if isinstance(info, dict) else {}


def read_stream(folder: Path) -> SimResult | None:
    """The record streamed into a partial folder, as far as it reached (status ``incomplete``),
    or None when no row is on disk or the stream is damaged."""
    import zarr

    m = rows_on_disk(folder)
    root = folder / STREAM
    try:
        progress = json.loads((root / PROGRESS).read_text())
        meta = json.loads((root / "meta.json").read_text())
        names = [str(n) for n in progress["signals"]]
        signals = {n: np.asarray(zarr.open_array(str(root / n), mode="r")[:m]) for n in names}
        r = max(1, int(meta.get("record_every", 1)))
        T = float(meta["sampling_period"])
        q, qd, current = signals["q"], signals["qd"], signals["I"]
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return None
    except Exception:  # zarr's own errors on a damaged array
        return None
    if m == 0 or any(len(a) != m for a in signals.values()):
        return None
    ticks = (m - 1) * r + 1
    final = np.concatenate([q[-1], qd[-1], current[-1]])
    meta.update(
        status="incomplete",
        ticks=ticks,
        wall_time_s=float(progress.get("wall_time_s", 0.0)),
        error=(
            f"the run was stopped without a chance to write its record (killed) after "
            f"t = {(ticks - 1) * T:.6g} s; the {m} rows streamed to disk are kept"
        ),
    )
    return SimResult(np.arange(m) * r * T, signals, final, meta)
