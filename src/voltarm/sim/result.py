"""The record of a simulation: tick times, named signals and metadata.

Plots, metrics and playback only read a :class:`SimResult` (like python-control's
``TimeResponseData``); nothing writes into it after the loop has made it.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from voltarm.errors import RunDirectoryError
from voltarm.sim.record_check import check_npz_headers, check_record, parse_meta

FloatArray = np.ndarray

#: What the loop records, with its unit (controllers may add more, e.g. ``f`` and ``ybar``).
SIGNAL_UNITS: dict[str, str] = {
    "t": "s",
    "q": "rad | m",
    "qd": "rad/s | m/s",
    "I": "A",
    "X": "m",  # the plant's true task pose (forward kinematics of q)
    "X_measured": "m",  # what the controller measured (only with uncertainty.sensor)
    "X_d": "m",
    "V_d": "m/s",
    "A_d": "m/s^2",
    "e": "m",
    "ed": "m/s",
    "edd": "m/s^2",
    "e_measured": "m",
    "ed_measured": "m/s",
    "edd_measured": "m/s^2",
    "v_cmd": "V",
    "v": "V",
    "phi": "V",
    "s": "-",
    "f": "V",
    "psi": "V",  # the lumped uncertainty f estimates, of the plant's true state
    "ybar": "V",
}


@dataclass(frozen=True)
class SimResult:
    """Signals sampled at the controller's ticks ``t_k = k T``, k = 0 .. len(t) - 1.

    State signals (``q, qd, I``) are the values measured at the tick; the voltages (``v_cmd``
    commanded, ``v`` applied after the amplifier) and ``phi`` are held from ``t_k`` to
    ``t_{k+1}``. ``final_state`` is ``[q, qd, I]`` at the end of the last interval.

    Attributes:
        t: Tick times [s], (N,).
        signals: Name -> array with N rows.
        final_state: Plant state after the last tick's interval.
        meta: JSON-serialisable facts about the run (robot, joints, T, status, ...).
    """

    t: FloatArray
    signals: Mapping[str, FloatArray]
    final_state: FloatArray
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> FloatArray:
        if name == "t":
            return self.t
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(
                f"no signal {name!r}; recorded: {', '.join(sorted(self.signals))}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name == "t" or name in self.signals

    def __iter__(self) -> Iterator[str]:
        return iter(self.signals)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def sampling_period(self) -> float:
        """T [s]."""
        return float(self.meta["sampling_period"])

    @property
    def record_period(self) -> float:
        """Time between two recorded rows [s]: T times ``record_every`` (1: every tick)."""
        return self.sampling_period * int(self.meta.get("record_every", 1))

    @property
    def completed(self) -> bool:
        """Whether the run reached its planned end."""
        return bool(self.meta.get("status", "completed") == "completed")

    # --- storage ------------------------------------------------------------------------------

    def save(self, path: str | Path) -> None:
        """Write every signal, the final state and the metadata to one ``.npz`` file."""
        arrays: dict[str, Any] = {name: np.asarray(a) for name, a in self.signals.items()}
        arrays.update(
            t=self.t, final_state=self.final_state, meta=np.array(json.dumps(dict(self.meta)))
        )
        # np.savez_compressed's layout (np.load reads it), at zlib level 1: the float signals
        # compress to the same size within 1 % as at numpy's level 6, in two thirds of the time
        import zipfile

        with zipfile.ZipFile(Path(path), "w", zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
            for name, a in arrays.items():
                with zf.open(f"{name}.npy", "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, np.asanyarray(a), allow_pickle=False)

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        """Read a result written by :meth:`save`, checked before use
        (:mod:`voltarm.sim.record_check`: array headers before allocating, then shapes, finite
        values and metadata).

        Raises:
            RunDirectoryError: If the file is missing, not a voltarm result, or not usable.
        """
        path = Path(path)
        if not path.is_file():
            raise RunDirectoryError(f"no results file at {str(path)!r}")
        check_npz_headers(path)  # before anything is allocated
        try:
            with np.load(path, allow_pickle=False) as data:
                files = set(data.files)
                if not {"t", "meta", "final_state"} <= files:
                    raise RunDirectoryError(
                        f"{str(path)!r} is not a voltarm result (it lacks t, meta, final_state)"
                    )
                meta = parse_meta(str(data["meta"]), path)
                signals = {k: data[k] for k in files - {"t", "meta", "final_state"}}
                t, final_state = data["t"], data["final_state"]
            check_record(t, signals, final_state, meta, path)
            return cls(t, signals, final_state, meta)
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, MemoryError) as exc:
            reason = str(exc) or type(exc).__name__
            raise RunDirectoryError(
                f"cannot read results {str(path)!r} (truncated or not a voltarm record): {reason}"
            ) from exc
