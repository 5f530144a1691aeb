"""What libraries print below voltarm: caught around their calls, folded into voltarm's errors.

Pinocchio's URDF parser (urdfdom, C++) prints its errors to the process's file descriptor 2,
where Python's ``sys.stderr`` cannot catch them; trimesh, assimp and numpy warn through Python's
``warnings``. A refusal must print one line, voltarm's, so the calls that parse a robot run
inside :func:`library_output`: file descriptor 2 points at a temporary file and warnings are
recorded, and the caller folds what was said into its error (:meth:`LibraryOutput.reason`) or
drops it when the call succeeded. The command line runs without numpy's floating-point
warnings (:func:`quiet_numerics`).
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field

#: At most this much of what a library printed is kept [bytes].
KEEP_BYTES = 65_536


@dataclass
class LibraryOutput:
    """What the libraries printed to file descriptor 2, and the warnings they gave.

    Attributes:
        text: The bytes written to file descriptor 2, decoded (the first :data:`KEEP_BYTES`).
        warnings: The messages of the warnings raised inside.
    """

    text: str = ""
    warnings: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        """Every non-empty line, stripped; the warnings last."""
        said = [line.strip() for line in self.text.splitlines() if line.strip()]
        return said + [w.strip() for w in self.warnings if w.strip()]

    def reason(self, limit: int = 200) -> str:
        """The first line that says something (urdfdom's ``Error:`` line first), or ``""``.

        urdfdom writes ``Error:   <what>`` and then ``at line N in <source file>``; the source
        location of the C++ parser is of no use to the user and is left out.
        """
        lines = [line for line in self.lines() if not line.startswith("at line ")]
        errors = [line for line in lines if line.lower().startswith("error")]
        first = (errors or lines or [""])[0]
        first = first.removeprefix("Error:").strip()
        return first if len(first) <= limit else first[: limit - 3] + "..."


#: Lines of a C++ library's exception text that say where in its sources it was raised.
_SOURCE_LINES = ("from file:", "in function:", "at line", "hint:")


def one_line(text: str, limit: int = 300) -> str:
    """A library's multi-line error text as one line: coal's (hpp-fcl's) and urdfdom's source
    locations and hints dropped, the rest joined with ``; ``."""
    lines = [line.strip() for line in str(text).splitlines() if line.strip()]
    kept = [line.removeprefix("message:").strip() for line in lines
            if not line.lower().startswith(_SOURCE_LINES)]  # fmt: skip
    joined = "; ".join(k for k in kept if k) or (lines[0] if lines else "")
    return joined if len(joined) <= limit else joined[: limit - 3] + "..."


@contextlib.contextmanager
def library_output() -> Iterator[LibraryOutput]:
    """Run the block with file descriptor 2 sent to a temporary file and warnings recorded.

    Yields the :class:`LibraryOutput`, filled when the block ends (also when it raises). Where
    file descriptor 2 cannot be redirected (no such descriptor), only warnings are caught.
    """
    out = LibraryOutput()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with _fd2_to_file(out):
                yield out
        finally:
            out.warnings = [str(w.message) for w in caught]


@contextlib.contextmanager
def _fd2_to_file(out: LibraryOutput) -> Iterator[None]:
    with contextlib.suppress(Exception):
        sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            with contextlib.suppress(Exception):
                sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.text = tmp.read(KEEP_BYTES).decode("utf-8", "replace")


#: numpy's floating-point warnings (``overflow encountered in square``, ...).
NUMPY_FP_WARNING = r"(overflow|underflow|divide by zero|invalid value) encountered"


@contextlib.contextmanager
def quiet_numerics() -> Iterator[None]:
    """Run the block without numpy's floating-point warnings.

    The command line runs inside it: numpy's warnings name a line of voltarm's code and print
    two lines each, while voltarm says what they lead to in its own words (a non-finite state,
    a diverged run, an unreachable point, a voltage a motor cannot give).
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=NUMPY_FP_WARNING, category=RuntimeWarning)
        yield
