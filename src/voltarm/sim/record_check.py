"""Checking a ``results.npz`` before it is used: run folders are shared, downloaded, damaged.

Two steps, each raising :class:`~voltarm.errors.RunDirectoryError` in one line:

- :func:`check_npz_headers`, before anything is allocated: every array's header inside the zip
  is read (``numpy.lib.format.read_magic`` and ``read_array_header_*``) and an array whose
  declared size, with the others, exceeds :data:`LOAD_MAX_BYTES` (a header declaring 10 GB), or
  that is not a plain numeric or text array, is refused;
- :func:`check_record`, on the loaded arrays: metadata that is a JSON object with a finite
  ``sampling_period > 0`` and a whole ``record_every >= 1``; a 1-D finite ``t``; every signal
  with one row per tick; ``q`` (N, n) and ``X_d`` (N, 3) present and finite; ``final_state``
  of at least ``n`` values (it may be non-finite: a run that diverged ends so).

:func:`check_matches_robot` then checks the record against the robot rebuilt from the folder's
``config.yaml`` (``play`` and ``export``).
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from voltarm.errors import RunDirectoryError
from voltarm.safe_yaml import MAX_BYTES, load_json

#: The most memory a record may take once loaded [bytes]: the largest record a run writes
#: (``voltarm.experiment.RECORD_MAX_BYTES``, 4 GB).
LOAD_MAX_BYTES = 4_000_000_000
#: The most arrays a record holds: the loop's signals, a controller's telemetry, ``t``,
#: ``final_state`` and ``meta`` are about 20.
MAX_ARRAYS = 256
#: The array kinds a record holds: floats, integers, booleans and the metadata's text.
_KINDS = "fiubU"


def _refuse(path: Path, problem: str) -> RunDirectoryError:
    return RunDirectoryError(f"results {str(path)!r}: {problem}; it is not a usable voltarm record")


def _header(fh: Any) -> tuple[tuple[int, ...], np.dtype[Any]]:
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
    elif version == (2, 0):
        shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
    else:
        raise ValueError(f"array format version {version} (voltarm writes 1.0 or 2.0)")
    return tuple(shape), dtype


def check_npz_headers(path: Path) -> None:
    """Refuse a ``.npz`` whose arrays would be too large or of the wrong kind, from their
    headers only (nothing is allocated).

    Raises:
        RunDirectoryError: Naming the array and what is wrong.
    """
    total = 0
    try:
        with zipfile.ZipFile(path) as zf:
            members = zf.infolist()
            if len(members) > MAX_ARRAYS:
                raise _refuse(path, f"{len(members)} arrays, more than {MAX_ARRAYS}")
            for info in members:
                name = info.filename.removesuffix(".npy")
                with zf.open(info) as fh:
                    shape, dtype = _header(fh)
                if dtype.kind not in _KINDS or dtype.hasobject:
                    raise _refuse(path, f"array {name!r} is of type {dtype} (not numbers)")
                size = math.prod(shape) * dtype.itemsize
                if size > info.file_size:  # the header claims more than the member holds
                    raise _refuse(
                        path,
                        f"array {name!r} declares {size} bytes (shape {shape}) but holds "
                        f"{info.file_size}",
                    )
                if name == "meta" and size > 4 * MAX_BYTES:
                    raise _refuse(path, f"its metadata declares {size} bytes")
                total += size
                if total > LOAD_MAX_BYTES:
                    raise _refuse(
                        path,
                        f"its arrays declare {total / 1e9:.3g} GB (array {name!r}: shape "
                        f"{shape}), more than the {LOAD_MAX_BYTES / 1e9:g} GB a run records",
                    )
    except RunDirectoryError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, SyntaxError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise _refuse(path, f"unreadable ({reason})") from exc


def parse_meta(text: str, path: Path) -> dict[str, Any]:
    """The record's metadata: a JSON object (with the limits of :mod:`voltarm.safe_yaml`).

    Raises:
        RunDirectoryError: If it is not JSON, or not an object.
    """
    meta = load_json(text, f"results {str(path)!r}: metadata", RunDirectoryError)
    if not isinstance(meta, dict):
        raise _refuse(path, f"its metadata is a {type(meta).__name__}, not a mapping")
    return meta


def _number(meta: Mapping[str, Any], key: str) -> Any:
    value = meta.get(key)
    return None if isinstance(value, bool) else value


def _check_meta(meta: Mapping[str, Any], path: Path) -> None:
    period = _number(meta, "sampling_period")
    if not isinstance(period, int | float) or not (math.isfinite(period) and period > 0):
        raise _refuse(path, f"metadata sampling_period is {meta.get('sampling_period')!r}")
    every = _number(meta, "record_every") if "record_every" in meta else 1
    if not isinstance(every, int) or every < 1:
        raise _refuse(path, f"metadata record_every is {meta.get('record_every')!r}")
    for key in ("experiment", "robot", "status"):
        if key in meta and not isinstance(meta[key], str):
            raise _refuse(path, f"metadata {key} is {meta[key]!r}, not text")


def _signal(signals: Mapping[str, np.ndarray], name: str, path: Path) -> np.ndarray:
    if name not in signals:
        raise _refuse(path, f"it has no signal {name!r}")
    return signals[name]


def check_record(
    t: np.ndarray,
    signals: Mapping[str, np.ndarray],
    final_state: np.ndarray,
    meta: Mapping[str, Any],
    path: Path,
) -> None:
    """Refuse loaded arrays that playback, figures and metrics could not use.

    Raises:
        RunDirectoryError: Naming what is missing, mis-shaped or not finite.
    """
    _check_meta(meta, path)
    if t.ndim != 1 or t.dtype.kind not in "fiu" or not np.all(np.isfinite(t)):
        raise _refuse(path, f"t has shape {t.shape} and type {t.dtype} (one finite time a tick)")
    ticks = t.shape[0]
    for name, array in signals.items():
        if array.ndim < 1 or array.shape[0] != ticks or array.dtype.kind not in "fiub":
            raise _refuse(
                path, f"signal {name!r} has shape {array.shape} for {ticks} ticks ({array.dtype})"
            )
    q = _signal(signals, "q", path)
    if q.ndim != 2 or q.shape[1] < 1 or not np.all(np.isfinite(q)):
        raise _refuse(path, f"q has shape {q.shape} or values that are not finite")
    x_d = _signal(signals, "X_d", path)
    if x_d.shape != (ticks, 3) or not np.all(np.isfinite(x_d)):
        raise _refuse(path, f"X_d has shape {x_d.shape} or values that are not finite")
    x = signals.get("X")
    if x is not None and (x.shape != (ticks, 3) or not np.all(np.isfinite(x))):
        raise _refuse(path, f"X has shape {x.shape} or values that are not finite")
    n = q.shape[1]
    if final_state.ndim != 1 or final_state.size < n or final_state.dtype.kind not in "fiu":
        raise _refuse(path, f"final_state has shape {final_state.shape} for {n} joints")


def check_matches_robot(result: Any, nq: int, path: Path) -> None:
    """Refuse a record whose joints are not those of the robot rebuilt from ``config.yaml``.

    Raises:
        RunDirectoryError: If the numbers of joints differ.
    """
    columns = result["q"].shape[1]
    if columns != nq:
        raise RunDirectoryError(
            f"results {str(path)!r}: q has {columns} joints but the robot of the run's "
            f"config.yaml has {nq}: the record and the config are from different runs"
        )
