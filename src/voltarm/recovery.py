"""What becomes of a partial folder whose run did not put it in place.

A run killed (``kill -9``, a crash, a power cut of the process) leaves its hidden
``.<name>.<random>.partial`` folder; the next command in the same parent folder (or
``voltarm recover``) claims it once its owner is gone (:func:`voltarm.partials.claim`) and:

- if it holds a whole record (``results.npz`` and ``summary.json`` readable: killed in the
  instant before the rename), puts it in place as the run it is;
- else if record rows were streamed into it (:mod:`voltarm.sim.stream`), builds ``results.npz``
  from them and puts it in place as ``<name>_<date-time>-incomplete/``, ``summary.json`` with
  ``"status": "incomplete"``, the metrics of the ticks kept, and the products ``"pending"``
  (``voltarm figures`` and ``voltarm export`` write them);
- else removes it (nothing of the run was kept: it was killed before its first write).
"""

from __future__ import annotations

import contextlib
import json
import shutil
from pathlib import Path
from typing import Any

from voltarm import partials
from voltarm.run_folder import PENDING, RESULTS, SUMMARY, stamp, write_summary
from voltarm.sim.stream import STREAM, read_info, read_stream
from voltarm.validation import check_name

INCOMPLETE = "incomplete"


def _name_of(path: Path, info: dict[str, Any]) -> str:
    """The run's name: from ``stream/info.json``, else from ``.<name>.<random>.partial``."""
    for candidate in (info.get("name"), path.name[1:].rsplit(".", 2)[0]):
        if isinstance(candidate, str):
            with contextlib.suppress(Exception):
                return check_name(candidate, "run name")
    return "run"


def _whole_record(path: Path) -> dict[str, Any] | None:
    """The summary of a partial folder that holds a whole record, else None."""
    from voltarm.sim import SimResult

    try:
        summary = json.loads((path / SUMMARY).read_text())
        SimResult.load(path / RESULTS)
    except Exception:  # missing, truncated, not JSON, too deep: not a whole record
        return None
    return summary if isinstance(summary, dict) and "status" in summary else None


def _incomplete(path: Path, info: dict[str, Any]) -> bool:
    """Write ``results.npz`` and ``summary.json`` from the stream; False if there is none."""
    from voltarm.analysis.metrics import summary as metrics_of

    result = read_stream(path)
    if result is None:
        return False
    try:
        metrics = metrics_of(result)
    except Exception:  # rows of a damaged stream: kept, without metrics
        metrics = {"steps": int(result.meta.get("ticks", len(result)))}
    extras = info.get("summary")
    if isinstance(extras, dict):
        metrics = {**extras, **metrics}
    metrics["status"] = INCOMPLETE
    metrics["reason"] = str(result.meta.get("error", "killed"))
    products = info.get("products")
    if isinstance(products, list) and products:
        metrics["products"] = {str(p): PENDING for p in products}
    result.save(path / RESULTS)
    write_summary(path, metrics)
    return True


def recover(partial: partials.Partial, parent: Path) -> Path | None:
    """Put a claimed orphan in place (a whole record, or the streamed rows as ``-incomplete``)
    and return its folder, or remove it and return None. A folder that cannot be written now
    is left as it is (and the lock dropped), for a later clean-up."""
    path = partial.path
    info = read_info(path)
    name = _name_of(path, info)
    when = info.get("stamp") if isinstance(info.get("stamp"), str) else stamp()
    try:
        whole = _whole_record(path)
        if whole is not None:
            suffix = "-failed" if whole.get("status") == "failed" else ""
        elif _incomplete(path, info):
            suffix = f"-{INCOMPLETE}"
        else:
            partial.discard()
            return None
        shutil.rmtree(path / STREAM, ignore_errors=True)
        return partials.place(partial, parent, f"{name}_{when}{suffix}")
    except Exception:  # cannot be written now (a full disk, ...): left for a later clean-up
        partial.close()
        return None


def recover_orphans(parent: Path) -> list[tuple[Path, Path | None]]:
    """Claim every orphan partial folder of ``parent`` and recover or remove it; returns
    ``(orphan, folder put in place or None)``."""
    out: list[tuple[Path, Path | None]] = []
    if not parent.is_dir():
        return out
    for path in sorted(parent.glob(f".*{partials.PARTIAL_SUFFIX}")):
        if not path.is_dir() or path.is_symlink():
            continue
        claimed = partials.claim(path)
        if claimed is None:
            continue
        out.append((path, recover(claimed, parent)))
    for debris in partials.new_debris(parent):
        shutil.rmtree(debris, ignore_errors=True)
    return out
