"""Hypothesis strategies of damage (issue 18, item 9), for ``tests/test_fuzz_damage.py``:

- :func:`run_folder_damage`: a good run folder damaged one to three times: files missing,
  truncated, replaced by bytes, by a folder, by a link (to a decoy outside the work folder, to
  the earlier run's file, to itself), made unreadable, swapped for another robot's or run's
  (mismatched), ``config.yaml`` given a hostile YAML shape, ``summary.json`` listing hostile
  products, ``results.npz`` with mutated arrays (dropped, NaN, empty, mis-shaped, a header
  declaring 100 G elements, text, objects, 1e300, a time that runs backwards) and metadata
  (not an object, nested 5000 deep, a hostile experiment name, ``record_every`` 0, a period of
  0 or NaN), extra or duplicate archive members;
- :func:`partial_folder`: an orphan (or live) partial folder with a damaged owner marker,
  stream progress, info, metadata, arrays or record, or a partial that is a link or a file;
- :func:`urdf_cache_entry` and :func:`urdf_cache_shape`: entries planted in the URDF cache
  (garbage, nested, of the wrong types, a true entry of another URDF with its valid digest, a
  link, a folder, a FIFO) and a cache folder that is a file or a link.

Every strategy returns plain data and the labels of what it drew; the appliers are in
``tests/fuzz_harness.py``.
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Sequence
from typing import Any

import numpy as np
from hypothesis import strategies as st

from fuzz_harness import base_config
from fuzz_shapes import PAYLOADS, yaml_text

FILES = ["results.npz", "summary.json", "config.yaml", "robot/robot.urdf", "robot/motors.yaml",
         "playback.html", "robot", "figures"]  # fmt: skip


def npz_bytes(arrays: dict[str, Any], extra: Sequence[tuple[str, bytes]] = ()) -> bytes:
    """A ``.npz`` archive of the arrays (bytes given as is), then the ``extra`` members."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, value in arrays.items():
            if isinstance(value, bytes):
                zf.writestr(f"{name}.npy", value)
                continue
            member = io.BytesIO()
            array = np.asanyarray(value)
            np.lib.format.write_array(member, array, allow_pickle=array.dtype.hasobject)
            zf.writestr(f"{name}.npy", member.getvalue())
        for name, data in extra:
            zf.writestr(name, data)
    return buf.getvalue()


HUGE_HEADER = (b"\x93NUMPY\x01\x00" + b"v\x00"
               + b"{'descr': '<f8', 'fortran_order': False, 'shape': (100000000000, 3), }"
               .ljust(117) + b"\n")  # fmt: skip

META = {"list": "[]", "empty": "{}", "nan": "NaN", "text": '"x"',
        "deep": "[" * 5000 + "]" * 5000, "duplicate_key": '{"a": 1, "a": 2}',
        "hostile_name": json.dumps({"experiment": PAYLOADS[0], "sampling_period": 0.001}),
        "record_every_0": json.dumps({"sampling_period": 0.001, "record_every": 0}),
        "record_every_-3": json.dumps({"sampling_period": 0.001, "record_every": -3}),
        "record_every_1e30": json.dumps({"sampling_period": 0.001, "record_every": 1e30}),
        "record_every_true": json.dumps({"sampling_period": 0.001, "record_every": True}),
        "record_every_2.5": json.dumps({"sampling_period": 0.001, "record_every": 2.5}),
        "period_-1": json.dumps({"sampling_period": -1}),
        "period_0": json.dumps({"sampling_period": 0}),
        "period_1e-300": json.dumps({"sampling_period": 1e-300}),
        "period_1e300": json.dumps({"sampling_period": 1e300}),
        "period_nan": '{"sampling_period": NaN}',
        "period_text": json.dumps({"sampling_period": "x"}),
        "ticks_planned_1e30": json.dumps({"ticks_planned": 10**30})}  # fmt: skip
SIGNAL_DAMAGE = ["drop", "nan", "inf", "empty", "shape", "huge", "strings", "object", "big",
                 "backwards", "short", "int", "scalar", "complex"]  # fmt: skip


@st.composite
def results_mutation(draw: st.DrawFn) -> tuple[str, Any]:
    """What to change in a good ``results.npz``: ``(signal, 'meta:*' or 'archive', value)``."""
    target = draw(st.sampled_from(["meta", "meta", "q", "t", "final_state", "v_cmd", "X_d",
                                   "archive"]))  # fmt: skip
    if target == "meta":
        key = draw(st.sampled_from(sorted(META)))
        return "meta:" + draw(st.sampled_from(["replace", "merge"])), (key, META[key])
    if target == "archive":
        return "archive", draw(st.sampled_from(["duplicate", "extra", "not_npy", "many",
                                                "nested_name"]))  # fmt: skip
    return target, draw(st.sampled_from(SIGNAL_DAMAGE))


@st.composite
def run_folder_damage(draw: st.DrawFn) -> list[tuple[str, str, Any]]:
    """One to three damages to a good run folder: ``(operation, file, argument)``."""
    out: list[tuple[str, str, Any]] = []
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["delete", "truncate", "bytes", "folder", "link", "link",
                                   "deep_json", "yaml", "results", "results", "results",
                                   "hostile_meta", "mismatch", "products", "chmod"]))  # fmt: skip
        name = draw(st.sampled_from(FILES))
        if op == "truncate":
            out.append((op, name, draw(st.integers(0, 400))))
        elif op == "bytes":
            out.append((op, name, draw(st.binary(max_size=64))))
        elif op == "link":
            out.append((op, name, draw(st.sampled_from(["decoy", "decoy_dir", "earlier", "self",
                                                        "dangling"]))))  # fmt: skip
        elif op == "results":
            out.append((op, "results.npz", draw(results_mutation())))
        elif op == "yaml":
            out.append((op, "config.yaml", draw(yaml_text(base_config()))))
        elif op == "mismatch":
            out.append((op, draw(st.sampled_from(["robot/robot.urdf", "config.yaml",
                                                  "results.npz"])), None))  # fmt: skip
        elif op == "products":
            kind = draw(st.sampled_from(["traversal", "hostile", "types", "status"]))
            out.append((op, "summary.json", kind))
        else:
            out.append((op, name, None))
    return out


def damage_labels(damages: list[tuple[str, str, Any]]) -> list[str]:
    """The labels of a folder's damages."""
    labels = []
    for op, name, arg in damages:
        if op == "results":
            what = arg[1][0] if isinstance(arg[1], tuple) else arg[1]
            labels.append(f"folder:results:{arg[0]}:{what}")
        elif op == "yaml":
            labels += [f"folder:config.yaml:{label}" for label in arg[1]]
        elif op in ("link", "products"):
            labels.append(f"folder:{op}:{arg}:{name}")
        else:
            labels.append(f"folder:{op}:{name}")
    return labels


@st.composite
def partial_folder(draw: st.DrawFn) -> dict[str, Any]:
    """An orphan (or not) partial folder: owner marker, stream progress, info, arrays."""
    pick = lambda *xs: draw(st.sampled_from(xs))  # noqa: E731
    return {
        "kind": pick("folder", "folder", "folder", "folder", "folder", "link", "file", "loop"),
        "owner": pick("dead", "dead", "garbage", "none", "empty", "huge", "negative", "live",
                      "other_host", "loop", "folder"),
        "progress": pick("good", "none", "rows_huge", "rows_negative", "rows_text", "deep",
                         "bytes", "no_signals", "more_rows"),
        "info": pick("good", "none", "deep", "list", "hostile_name", "traversal_name"),
        "meta": pick("good", "none", "garbage", "no_period"),
        "arrays": pick("good", "truncated_chunk", "no_metadata", "none", "garbage_metadata",
                       "link_chunk"),
        "record": pick("none", "none", "whole", "garbage_summary"),
    }  # fmt: skip


def partial_labels(shape: dict[str, Any]) -> list[str]:
    """The labels of a partial folder's shape (its parts that are not good)."""
    good = {"kind": "folder", "owner": "dead", "progress": "good", "info": "good",
            "meta": "good", "arrays": "good", "record": "none"}  # fmt: skip
    return [f"partial:{k}:{v}" for k, v in shape.items() if good.get(k) != v] or ["partial:plain"]


@st.composite
def urdf_cache_entry(draw: st.DrawFn) -> tuple[str, bytes]:
    """What is planted as the URDF cache's entry of a URDF: ``(kind, content)``."""
    kind = draw(st.sampled_from(["garbage", "deep", "empty_json", "list", "wrong_types",
                                 "binary", "foreign", "foreign", "tampered", "link", "folder",
                                 "fifo", "huge"]))  # fmt: skip
    content = {"garbage": b"{not json", "deep": b"[" * 100_000 + b"]" * 100_000,
               "empty_json": b"{}", "list": b"[1, 2, 3]",
               "wrong_types": json.dumps({"name": 3, "links": "x", "joints": {"a": None}}).encode(),
               "huge": b" " * 5_000_000 + b"{}"}.get(kind)  # fmt: skip
    if content is None:
        content = draw(st.binary(min_size=1, max_size=64)) if kind == "binary" else b""
    return kind, content


@st.composite
def urdf_cache_shape(draw: st.DrawFn) -> str:
    """The shape of the cache folder itself."""
    return draw(st.sampled_from(["folder"] * 6 + ["file", "link_elsewhere", "missing_parent",
                                                  "entry_per_other_urdf"]))  # fmt: skip
