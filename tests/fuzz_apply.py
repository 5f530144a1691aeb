"""The appliers of the damage shapes of ``tests/fuzz_damage.py`` to folders on disk.

A damage never writes through a link: every link the fuzzer makes points to a decoy outside
the work folder (or to the earlier run, or to itself), and a file is rewritten only after the
link at its name, if any, is removed (``_write``). The earlier harness wrote the damage through
its own links, into ``/etc/passwd`` as root.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from fuzz_damage import HUGE_HEADER, npz_bytes
from fuzz_harness import remove
from fuzz_shapes import PAYLOADS

#: A damage that cannot be applied (a file it expects was removed or broken by an earlier one,
#: an archive that no longer opens: ``BadZipFile``, ``EOFError``, ...) is skipped.
SKIPPED = (Exception,)


def _write(path: Path, data: bytes | str) -> None:
    """Write ``data`` at ``path``, replacing a link there rather than following it."""
    if path.is_symlink() or path.is_dir():
        remove(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data.encode() if isinstance(data, str) else data)


def _signal(value: str, old: np.ndarray) -> Any:
    table: dict[str, Any] = {
        "nan": lambda: np.full(old.shape, np.nan), "inf": lambda: np.full(old.shape, np.inf),
        "empty": lambda: np.zeros((0,)), "shape": lambda: np.zeros((3, 7, 2)),
        "strings": lambda: np.array(["a", "b"]), "object": lambda: np.array([{"a": 1}, None]),
        "big": lambda: np.full(old.shape, 1e300), "backwards": lambda: old[::-1].copy(),
        "short": lambda: old[: max(1, len(old) // 2)], "int": lambda: old.astype(np.int64),
        "scalar": lambda: np.array(1.5), "complex": lambda: old.astype(complex),
        "huge": lambda: HUGE_HEADER,
    }  # fmt: skip
    return table[value]()


def _npy(array: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array(buf, array)
    return buf.getvalue()


def _damage_results(path: Path, target: str, value: Any) -> None:
    with np.load(path, allow_pickle=False) as data:
        arrays: dict[str, Any] = {k: data[k] for k in data.files}
    extra: list[tuple[str, bytes]] = []
    if target.startswith("meta:"):
        value = value[1]  # (name, text)
        if target == "meta:merge":
            with contextlib.suppress(ValueError, TypeError, RecursionError):
                value = json.dumps(json.loads(str(arrays["meta"])) | json.loads(value))
        arrays["meta"] = np.array(value)
    elif target == "archive":
        member = {"duplicate": ("q.npy", _npy(np.zeros((5, 3)))),
                  "extra": ("evil.npy", b"\x93NUMPY\x01\x00"), "not_npy": ("notes.txt", b"hi"),
                  "nested_name": ("../../escape.npy", _npy(np.zeros(2)))}.get(value)  # fmt: skip
        if value == "many":
            extra = [(f"m{i}.npy", b"") for i in range(300)]
        elif member:
            extra = [member]
    elif value == "drop":
        arrays.pop(target, None)
    else:
        arrays[target] = _signal(value, np.asarray(arrays[target]))
    _write(path, npz_bytes(arrays, extra))


OTHER_ARM = ('<robot name="other"><link name="base"/><joint name="a" type="revolute">'
             '<parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><limit lower="-3" '
             'upper="3" effort="10" velocity="2"/></joint><link name="l1"><inertial><mass '
             'value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
             '</inertial></link><joint name="t" type="fixed"><parent link="l1"/><child '
             'link="tool0"/></joint><link name="tool0"/></robot>')  # fmt: skip
PRODUCTS = {"traversal": {"../../escape": "pending", "/tmp/x": "pending", "figures": "pending"},
            "hostile": {PAYLOADS[0]: "pending", "playback.html": PAYLOADS[1]},
            "types": [1, 2], "status": None}  # fmt: skip


def _mismatch(folder: Path, name: str) -> None:
    if name == "robot/robot.urdf":
        _write(folder / name, OTHER_ARM)
    elif name == "config.yaml":
        cfg = yaml.safe_load((folder / name).read_text())
        cfg["robot"]["locked_joints"] = {}
        _write(folder / name, yaml.safe_dump(cfg))
    else:
        with np.load(folder / name) as data:
            arrays = {k: data[k] for k in data.files}
        arrays["q"] = arrays["q"][:, :1]
        _write(folder / name, npz_bytes(arrays))


def _link(folder: Path, path: Path, name: str, arg: str) -> None:
    decoy = folder.parents[2] / "decoy"  # <base>/work/out/<folder> -> <base>/decoy
    target = {"decoy": decoy / "decoy.txt", "decoy_dir": decoy / "decoy_dir",
              "earlier": folder.parent / "earlier" / name, "self": path,
              "dangling": decoy / "missing"}[arg]  # fmt: skip
    remove(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.symlink_to(target)


def _apply(folder: Path, op: str, name: str, arg: Any) -> None:
    path = folder / name
    if op == "delete":
        remove(path)
    elif op == "truncate" and path.is_file() and not path.is_symlink():
        path.write_bytes(path.read_bytes()[:arg])
    elif op == "bytes":
        _write(path, arg)
    elif op == "folder":
        remove(path)
        path.mkdir(parents=True, exist_ok=True)
    elif op == "link":
        _link(folder, path, name, arg)
    elif op == "deep_json":
        _write(path, "[" * 100_000 + "]" * 100_000)
    elif op == "yaml":
        _write(path, arg[0])
    elif op == "results" and path.is_file() and not path.is_symlink():
        _damage_results(path, *arg)
    elif op == "hostile_meta" and (folder / "results.npz").is_file():
        _damage_results(folder / "results.npz", "meta:merge",
                        ("hostile", json.dumps({"experiment": PAYLOADS[0]})))  # fmt: skip
    elif op == "mismatch" and path.is_file() and not path.is_symlink():
        _mismatch(folder, name)
    elif op == "products" and path.is_file() and not path.is_symlink():
        summary = json.loads(path.read_text())
        summary["products" if arg != "status" else "status"] = PRODUCTS[arg]
        _write(path, json.dumps(summary))
    elif op == "chmod" and path.exists() and not path.is_symlink():
        path.chmod(0)


def damage_folder(folder: Path, damages: list[tuple[str, str, Any]]) -> None:
    """Apply the damages of :func:`fuzz_damage.run_folder_damage`."""
    import warnings

    for op, name, arg in damages:
        with contextlib.suppress(*SKIPPED), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # zipfile's "Duplicate name"
            _apply(folder, op, name, arg)


def _owner(kind: str) -> str | None:
    from voltarm.partials import owner_text

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    return {"dead": f"{dead.pid} - {os.uname().nodename}\n", "garbage": "\x00\xff zz",
            "empty": "", "huge": f"{2**80} 1 h", "negative": "-5", "live": owner_text(),
            "other_host": f"{os.getpid()} 1 another-host\n"}.get(kind)  # fmt: skip


STREAM_EDITS = {
    ("progress", "rows_huge"): ("progress.json", '{"rows": 1e300, "signals": ["q"]}'),
    ("progress", "rows_negative"): ("progress.json", '{"rows": -3, "signals": ["q"]}'),
    ("progress", "rows_text"): ("progress.json", '{"rows": "many", "signals": "q"}'),
    ("progress", "more_rows"): ("progress.json", '{"rows": 5000, "signals": ["q", "t"]}'),
    ("progress", "deep"): ("progress.json", "[" * 100_000 + "]" * 100_000),
    ("progress", "bytes"): ("progress.json", "\x00\x01\x02"),
    ("progress", "no_signals"): ("progress.json", '{"rows": 20}'),
    ("info", "deep"): ("info.json", "{" * 50_000 + "}" * 50_000),
    ("info", "list"): ("info.json", "[1, 2]"),
    ("info", "hostile_name"): ("info.json", json.dumps({"name": PAYLOADS[0]})),
    ("info", "traversal_name"): ("info.json", json.dumps({"name": "../../escape",
                                                          "stamp": "../x"})),
    ("meta", "garbage"): ("meta.json", "{{{"),
    ("meta", "no_period"): ("meta.json", '{"record_every": 1}'),
    ("arrays", "garbage_metadata"): ("q/zarr.json", "{nope"),
}  # fmt: skip


def _stream(path: Path, template: Path) -> None:
    from voltarm.sim import SimResult
    from voltarm.sim.stream import SegmentStream

    result = SimResult.load(template / "results.npz")
    info = {"name": "run", "stamp": "20200101-000000", "summary": {"experiment": "run"},
            "products": ["figures"]}  # fmt: skip
    stream = SegmentStream(path, info, flush_every_s=0.0, max_cost_ratio=0.0)
    stream(0, {k: v[:20] for k, v in result.signals.items()},
           {**result.meta, "ticks_planned": 10 * len(result)})  # fmt: skip


def _damage_stream(root: Path, shape: dict[str, Any]) -> None:
    for (key, value), (name, text) in STREAM_EDITS.items():
        if shape[key] == value:
            _write(root / name, text)
    for key, name in (("meta", "meta.json"), ("info", "info.json")):
        if shape[key] == "none":
            (root / name).unlink(missing_ok=True)
    if shape["arrays"] == "no_metadata":
        (root / "q" / "zarr.json").unlink(missing_ok=True)
    chunks = [c for c in (root / "v").rglob("*") if c.is_file() and c.name != "zarr.json"]
    for chunk in chunks:
        if shape["arrays"] == "truncated_chunk":
            chunk.write_bytes(chunk.read_bytes()[:10])
        elif shape["arrays"] == "link_chunk":
            remove(chunk)
            chunk.symlink_to(root.parents[3] / "decoy" / "decoy.txt")


def make_partial(out: Path, template: Path, shape: dict[str, Any], tag: str) -> Path:
    """A partial folder of the given shape, as a killed run might leave (or worse)."""
    path = out / f".run.{tag}.partial"
    decoy = out.parents[1] / "decoy" / "decoy_dir"
    if shape["kind"] == "link":
        path.symlink_to(decoy)
        return path
    if shape["kind"] == "file":
        path.write_text("a file named like a partial folder")
        return path
    if shape["kind"] == "loop":
        path.symlink_to(path)
        return path
    path.mkdir()
    owner = _owner(shape["owner"])
    if shape["owner"] == "loop":
        (path / ".owner").symlink_to(path / ".owner")
    elif shape["owner"] == "folder":
        (path / ".owner").mkdir()
    elif owner is not None:
        (path / ".owner").write_text(owner)
    shutil.copy(template / "config.yaml", path / "config.yaml")
    if shape["arrays"] != "none" or shape["progress"] != "none":
        _stream(path, template)
    if (path / "stream").is_dir():
        _damage_stream(path / "stream", shape)
    if shape["record"] in ("whole", "garbage_summary"):
        shutil.copy(template / "results.npz", path / "results.npz")
        summary = (template / "summary.json").read_text() if shape["record"] == "whole" \
            else '{"status": '  # fmt: skip
        (path / "summary.json").write_text(summary)
    return path


def plant_cache(cache: Path, shape: str, kind: str, content: bytes, urdf_text: str,
                true_entry: bytes) -> None:  # fmt: skip
    """Make the URDF cache folder of ``shape`` and plant an entry of ``kind`` for ``urdf_text``
    (``foreign``: the SCARA's true entry, its digest valid, under another URDF's name;
    ``tampered``: that entry with a joint renamed)."""
    import hashlib

    remove(cache)
    decoy = cache.parents[1] / "decoy" / "decoy_dir"
    if shape == "file":
        cache.write_text("a file where the cache folder goes")
        return
    if shape == "link_elsewhere":  # the user's own choice: written through, as they asked
        elsewhere = cache.parents[1] / "cache_elsewhere"
        remove(elsewhere)
        elsewhere.mkdir()
        cache.symlink_to(elsewhere)
        return
    cache.mkdir()
    if shape == "missing_parent":
        return
    name = hashlib.sha256(urdf_text.encode()).hexdigest()[:32] + ".json"
    entry = cache / name
    if kind == "foreign":
        content = true_entry
    elif kind == "tampered":
        content = true_entry.replace(b"joint2", b"jointX")
    if kind == "link":
        entry.symlink_to(decoy.parent / "decoy.txt")
    elif kind == "folder":
        entry.mkdir()
    elif kind == "fifo":
        os.mkfifo(entry)
    else:
        entry.write_bytes(content)
    if shape == "entry_per_other_urdf":
        (cache / ("0" * 32 + ".json")).write_bytes(true_entry)
