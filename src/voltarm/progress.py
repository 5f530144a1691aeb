"""Progress of long work: a tqdm bar on a terminal, plain dated lines in a log.

A tqdm bar redraws itself with carriage returns; written to a file (a cluster job's log, ``2>
run.log``, a CI log) every frame stays in it, and with ``leave=False`` the last one too.
:func:`progress_bar` gives the bar only when its stream is a terminal; otherwise a
:class:`LineProgress` that writes one whole line at most every ``every`` seconds (nothing for
work shorter than that) and a last line at the end of work that wrote any.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

LINE_EVERY_S = 30.0
"""Seconds between two lines of a :class:`LineProgress`."""


class LineProgress:
    """The part of tqdm's interface voltarm uses (``n``, ``update``, ``close``), as lines.

    Args:
        total: The count at completion (None: unknown).
        initial: The count already done.
        desc: What is counted, at the start of each line.
        unit: The unit of the count (``tick``, ``run``, ``trial``).
        disable: Write nothing.
        file: The stream of the lines.
        every: Seconds between two lines.
        clock: The time source (seconds; tests pass their own).
    """

    def __init__(
        self,
        total: int | None = None,
        initial: int = 0,
        desc: str | None = None,
        unit: str = "it",
        disable: bool = False,
        file: TextIO | None = None,
        every: float = LINE_EVERY_S,
        clock: Any = time.monotonic,
    ) -> None:
        self.n, self.total, self._start_n = initial, total, initial
        self._desc, self._unit, self._disable = desc or "progress", unit, disable
        self._file, self._every, self._clock = file or sys.stderr, every, clock
        self._start = self._last = clock()
        self._lines = 0
        self._closed = False

    def update(self, k: int = 1) -> None:
        """Count ``k`` more; write a line if ``every`` seconds passed since the last."""
        self.n += k
        now = self._clock()
        if not self._disable and now - self._last >= self._every:
            self._last = now
            self._write(now, done=False)

    def close(self) -> None:
        """A last line, if the work wrote any (short work leaves the log as it was)."""
        if self._closed:
            return
        self._closed = True
        if self._lines and not self._disable:
            self._write(self._clock(), done=True)

    def _write(self, now: float, done: bool) -> None:
        elapsed = now - self._start
        count = f"{self.n}/{self.total}" if self.total else f"{self.n}"
        text = f"{self._desc}: {count} {self._unit}s"
        if self.total:
            text += f" ({100.0 * self.n / self.total:.0f} %)"
        text += f", {elapsed:.0f} s"
        rate = (self.n - self._start_n) / elapsed if elapsed > 0 else 0.0
        if done:
            text += ", done"
        elif self.total and rate > 0:
            text += f", about {(self.total - self.n) / rate:.0f} s left"
        print(text, file=self._file, flush=True)
        self._lines += 1


def progress_bar(file: TextIO | None = None, **options: Any) -> Any:
    """A tqdm bar when ``file`` (default stderr) is a terminal, else a :class:`LineProgress`.

    Args:
        file: The stream.
        **options: tqdm's ``total``, ``initial``, ``desc``, ``unit``, ``disable``; other tqdm
            options (``leave``, ``mininterval``) are used on a terminal only.
    """
    stream = file or sys.stderr
    isatty = getattr(stream, "isatty", None)
    if isatty is not None and isatty():
        from tqdm import tqdm

        return tqdm(file=stream, **options)
    keep = ("total", "initial", "desc", "unit", "disable")
    return LineProgress(file=stream, **{k: v for k, v in options.items() if k in keep})
