"""Hypothesis strategies that generate *shapes* of hostile input, not only values (issue 18,
item 9), for ``tests/test_fuzz_shapes.py``:

- :func:`yaml_text`: a document (a config, a study spec, a motor table, a scenario file) emitted
  as YAML text from a tree that may hold anchors and aliases (up to alias bombs), deep nesting,
  duplicate keys, keys of every type (numbers, booleans, null, sequences, mappings), merge keys
  and tags;
- :func:`urdf_text`: a robot description from scratch: a joint graph (chains, trees, cycles,
  links with two parents, joints naming missing links), joint types, limits, axes, mimics,
  inertias (missing, negative, not positive definite, non-finite), mesh paths (relative,
  missing, absolute, ``file://``, ``package://`` climbing out) and a robot name that carries
  markup;
- :func:`run_folder_damage`, :func:`partial_folder`, :func:`urdf_cache_entry`: damaged run
  folders (files missing, truncated, replaced, made folders or links, ``results.npz`` with
  mutated arrays and metadata, hostile names), orphan partial folders with damaged streams, and
  planted URDF-cache entries.

Every strategy returns plain data (text, bytes, operations) that the test writes to disk.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from dataclasses import dataclass
from typing import Any

import numpy as np
from hypothesis import strategies as st

#: What a shared page must never run: a payload is hostile markup around this marker.
XSS = "XSSMARK"
PAYLOADS = [
    f"</title></div></script><script>{XSS}()</script>",
    f'"><img src=x onerror={XSS}()>',
    f"</script><svg onload={XSS}()>",
]
#: Raw (unescaped) forms of the payloads: none may appear in an HTML page.
RAW_MARKUP = [f"<script>{XSS}", f"onerror={XSS}", f"<svg onload={XSS}"]

# --- YAML shapes ------------------------------------------------------------------------------


@dataclass
class Node:
    """A YAML node: ``kind`` is scalar, map, seq, alias, deep or bomb."""

    kind: str
    value: Any = None
    anchor: str | None = None
    tag: str | None = None


def to_node(value: Any) -> Node:
    """A plain Python value as a node tree (mappings keep their pairs, duplicates allowed)."""
    if isinstance(value, dict):
        return Node("map", [(to_node(k), to_node(v)) for k, v in value.items()])
    if isinstance(value, list):
        return Node("seq", [to_node(v) for v in value])
    return Node("scalar", value)


def _scalar(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return json.dumps(str(value))  # a double-quoted YAML scalar


def emit(node: Node) -> str:
    """The node as flow-style YAML text."""
    parts: list[str] = []

    def walk(n: Node) -> None:
        if n.anchor:
            parts.append(f"&{n.anchor} ")
        if n.tag:
            parts.append(f"{n.tag} ")
        if n.kind == "scalar":
            parts.append(_scalar(n.value))
        elif n.kind == "alias":
            parts.append(f"*{n.value}")
        elif n.kind == "seq":
            parts.append("[")
            for i, item in enumerate(n.value):
                parts.append(", " if i else "")
                walk(item)
            parts.append("]")
        elif n.kind == "map":
            parts.append("{")
            for i, (k, v) in enumerate(n.value):
                parts.append(", " if i else "")
                if k.kind in ("seq", "map"):
                    parts.append("? ")
                walk(k)
                parts.append(": ")
                walk(v)
            parts.append("}")
        elif n.kind == "deep":  # (depth, opener): nesting written out, not recursed
            depth, opener = n.value
            close = {"[": "]", "{a: ": "}"}[opener]
            parts.append(opener * depth + "1" + close * depth)
        elif n.kind == "bomb":  # (levels, width): a billion-laughs chain of aliases
            levels, width = n.value
            parts.append("[")
            for level in range(levels):
                items = "1" if level == 0 else ", ".join([f"*b{level - 1}"] * width)
                parts.append(f"&b{level} [{items}]" + (", " if level < levels - 1 else ""))
            parts.append("]")

    walk(node)
    return "".join(parts)


KEY_SHAPES = [0, 1.5, True, None, -7, "", "duration"]


@st.composite
def _shape(draw: st.DrawFn, anchors: list[str]) -> Node:
    """A hostile value shape."""
    kind = draw(st.sampled_from(["deep", "bomb", "alias", "tag", "seqkey", "mapkey", "merge"]))
    if kind == "deep":
        return Node(
            "deep",
            (draw(st.sampled_from([50, 400, 3000, 20000])), draw(st.sampled_from(["[", "{a: "]))),
        )
    if kind == "bomb":
        return Node("bomb", (draw(st.integers(2, 12)), draw(st.integers(2, 12))))
    if kind == "alias" and anchors:
        return Node("alias", draw(st.sampled_from(anchors)))
    if kind == "tag":
        tag = draw(
            st.sampled_from(
                [
                    "!!binary",
                    "!!set",
                    "!!timestamp",
                    "!!python/object:os.system",
                    "!!str",
                    "!!float",
                    "!custom",
                ]
            )
        )
        return Node(
            "scalar", draw(st.sampled_from(["aGVsbG8=", "2020-01-01", "1e3", "x"])), tag=tag
        )
    if kind == "seqkey":
        return Node(
            "map", [(Node("seq", [Node("scalar", 1), Node("scalar", 2)]), Node("scalar", 1))]
        )
    if kind == "mapkey":
        return Node(
            "map", [(Node("map", [(Node("scalar", "a"), Node("scalar", 1))]), Node("scalar", 1))]
        )
    target = draw(st.sampled_from(anchors)) if anchors else None
    if target is None:
        return Node("scalar", draw(st.sampled_from([None, 0, "x"])))
    return Node("map", [(Node("scalar", "<<"), Node("alias", target))])


def _containers(node: Node, path: tuple[int, ...] = ()) -> list[tuple[Node, tuple[int, ...]]]:
    out = [(node, path)] if node.kind in ("map", "seq") else []
    items = (
        node.value
        if node.kind == "seq"
        else [v for _, v in node.value]
        if node.kind == "map"
        else []
    )
    for i, child in enumerate(items):
        out.extend(_containers(child, (*path, i)))
    return out


@st.composite
def yaml_text(draw: st.DrawFn, base: Any) -> str:
    """``base`` (a plain document) emitted as YAML after one to three structural changes:
    anchors and aliases, alias bombs, deep nesting, duplicate keys, keys of other types, merge
    keys, tags."""
    root = to_node(base)
    anchors: list[str] = []
    for step in range(draw(st.integers(1, 3))):
        containers = _containers(root)
        node, _ = draw(st.sampled_from(containers))
        op = draw(st.sampled_from(["anchor", "replace", "duplicate", "keytype", "add"]))
        items = node.value
        if not items:
            continue
        i = draw(st.integers(0, len(items) - 1))
        if op == "anchor":  # a valid shape: an anchored subtree used again elsewhere
            target = items[i][1] if node.kind == "map" else items[i]
            target.anchor = f"a{step}"
            anchors.append(target.anchor)
        elif op == "replace":
            shape = draw(_shape(anchors))
            if node.kind == "map":
                items[i] = (items[i][0], shape)
            else:
                items[i] = shape
        elif op == "duplicate" and node.kind == "map":
            key, _value = items[i]
            items.append(
                (
                    Node("scalar", key.value),
                    draw(_shape(anchors)) if draw(st.booleans()) else Node("scalar", 0),
                )
            )
        elif op == "keytype" and node.kind == "map":
            items[i] = (Node("scalar", draw(st.sampled_from(KEY_SHAPES))), items[i][1])
        else:
            shape = draw(_shape(anchors))
            if node.kind == "map":
                items.append(
                    (Node("scalar", draw(st.sampled_from(["x", "robot", "motors"]))), shape)
                )
            else:
                items.append(shape)
    return emit(root)


# --- URDF shapes ------------------------------------------------------------------------------

JOINT_TYPES = [
    "revolute",
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
    "",
]
MESHES = [
    "part.stl",
    "missing.stl",
    "/etc/passwd",
    "file:///etc/hostname",
    "package://../../../../etc/passwd",
    "package://nopkg/x.stl",
    "../outside.stl",
    "",
]
NUMBERS = ["1", "0", "-1", "1e308", "nan", "inf", "-0", "abc", "1e-300"]


@st.composite
def _inertial(draw: st.DrawFn) -> str:
    kind = draw(st.sampled_from(["good", "good", "none", "negative", "not_pd", "garbage"]))
    if kind == "none":
        return ""
    mass, d = "1.0", ("0.01", "0.01", "0.01")
    if kind == "negative":
        mass = "-1.0"
    elif kind == "not_pd":
        d = ("0.01", "0.01", "1.0")  # violates the triangle inequality
    elif kind == "garbage":
        mass = draw(st.sampled_from(NUMBERS))
        d = tuple(draw(st.sampled_from(NUMBERS)) for _ in range(3))  # type: ignore[assignment]
    return (
        f'<inertial><mass value="{mass}"/><origin xyz="0 0 0.1"/>'
        f'<inertia ixx="{d[0]}" iyy="{d[1]}" izz="{d[2]}" ixy="0" ixz="0" iyz="0"/>'
        "</inertial>"
    )


@st.composite
def urdf_text(draw: st.DrawFn) -> tuple[str, list[str]]:
    """A URDF and its link names."""
    n = draw(st.integers(1, 6))
    links = [f"l{i}" for i in range(n)] + ["tool0"]
    body = []
    for name in links:
        geometry = ""
        if draw(st.integers(0, 3)) == 0:
            mesh = draw(st.sampled_from(MESHES))
            geometry = f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>'
        if draw(st.integers(0, 9)) == 0:
            continue  # a missing link (joints may still name it)
        body.append(
            f'<link name="{name}">{draw(_inertial()) if name != "l0" else ""}{geometry}</link>'
        )
    if draw(st.integers(0, 9)) == 0 and body:
        body.append(body[-1])  # a link defined twice
    for j in range(1, len(links)):
        graph = draw(st.sampled_from(["chain"] * 6 + ["tree", "cycle", "self", "missing"]))
        parent = {
            "chain": links[j - 1],
            "tree": links[draw(st.integers(0, j - 1))],
            "cycle": links[-1],
            "self": links[j],
            "missing": "nowhere",
        }[graph]
        kind = draw(st.sampled_from(JOINT_TYPES)) if links[j] != "tool0" else "fixed"
        limit = ""
        if draw(st.integers(0, 4)):
            lo, hi = (draw(st.sampled_from(["-1", "1", "0", "nan", "5", "-5"])) for _ in "lh")
            limit = f'<limit lower="{lo}" upper="{hi}" effort="50" velocity="2"/>'
        axis = draw(st.sampled_from(["0 0 1", "0 0 1", "1 0 0", "0 0 0", "nan 0 1", "a b c"]))
        mimic = '<mimic joint="j1"/>' if j > 1 and draw(st.integers(0, 9)) == 0 else ""
        body.append(
            f'<joint name="j{j}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{links[j]}"/><origin xyz="0 0 0.2"/><axis xyz="{axis}"/>{limit}'
            f"{mimic}</joint>"
        )
    name = draw(st.sampled_from(["arm", "arm", PAYLOADS[0], PAYLOADS[1], "a&b"]))
    robot = name.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")
    return f'<?xml version="1.0"?>\n<robot name="{robot}">' + "".join(body) + "</robot>\n", links


# --- damaged run folders, partial folders, caches ---------------------------------------------

FILES = [
    "results.npz",
    "summary.json",
    "config.yaml",
    "robot/robot.urdf",
    "robot/motors.yaml",
    "playback.html",
]


def npz_bytes(arrays: dict[str, Any]) -> bytes:
    """A ``.npz`` archive of the arrays (a crafted ``.npy`` header: bytes given as is)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, value in arrays.items():
            if isinstance(value, bytes):
                zf.writestr(f"{name}.npy", value)
                continue
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
            zf.writestr(f"{name}.npy", member.getvalue())
    return buf.getvalue()


HUGE_HEADER = (
    b"\x93NUMPY\x01\x00"
    + b"v\x00"
    + b"{'descr': '<f8', 'fortran_order': False, 'shape': (100000000000, 3), }".ljust(117)
    + b"\n"
)


@st.composite
def results_mutation(draw: st.DrawFn) -> tuple[str, Any]:
    """What to change in a good ``results.npz``: ``(signal or 'meta', new value)``."""
    target = draw(st.sampled_from(["meta", "meta", "q", "t", "final_state", "v_cmd"]))
    if target == "meta":
        meta = draw(
            st.sampled_from(
                [
                    "[]",
                    "{}",
                    "NaN",
                    '"x"',
                    "[" * 5000 + "]" * 5000,
                    json.dumps({"experiment": PAYLOADS[0], "sampling_period": 0.001}),
                    json.dumps({"sampling_period": 0.001, "record_every": 0}),
                    json.dumps({"sampling_period": -1}),
                    json.dumps({"sampling_period": "x"}),
                ]
            )
        )
        return "meta:" + draw(st.sampled_from(["replace", "merge"])), meta
    value = draw(st.sampled_from(["drop", "nan", "empty", "shape", "huge", "strings"]))
    return target, value


@st.composite
def run_folder_damage(draw: st.DrawFn) -> list[tuple[str, str, Any]]:
    """One to three damages to a good run folder: ``(operation, file, argument)``."""
    out = []
    for _ in range(draw(st.integers(1, 3))):
        op = draw(
            st.sampled_from(
                [
                    "delete",
                    "truncate",
                    "bytes",
                    "folder",
                    "link",
                    "deep_json",
                    "yaml",
                    "results",
                    "results",
                    "hostile_meta",
                ]
            )
        )
        name = draw(st.sampled_from(FILES))
        if op == "truncate":
            out.append((op, name, draw(st.integers(0, 400))))
        elif op == "bytes":
            out.append((op, name, draw(st.binary(max_size=64))))
        elif op == "results":
            out.append((op, "results.npz", draw(results_mutation())))
        elif op == "yaml":
            out.append((op, "config.yaml", None))
        else:
            out.append((op, name, None))
    return out


@st.composite
def partial_folder(draw: st.DrawFn) -> dict[str, Any]:
    """An orphan (or not) partial folder: owner marker, stream progress, info, arrays."""
    return {
        "owner": draw(
            st.sampled_from(["dead", "dead", "garbage", "none", "empty", "huge", "negative"])
        ),
        "progress": draw(
            st.sampled_from(
                [
                    "good",
                    "none",
                    "rows_huge",
                    "rows_negative",
                    "rows_text",
                    "deep",
                    "bytes",
                    "no_signals",
                ]
            )
        ),
        "info": draw(st.sampled_from(["good", "none", "deep", "list", "hostile_name"])),
        "meta": draw(st.sampled_from(["good", "none", "garbage", "no_period"])),
        "arrays": draw(
            st.sampled_from(["good", "truncated_chunk", "no_metadata", "none", "garbage_metadata"])
        ),
        "record": draw(st.sampled_from(["none", "none", "whole", "garbage_summary"])),
    }


@st.composite
def urdf_cache_entry(draw: st.DrawFn) -> bytes:
    """Content planted as the URDF cache's entry of a URDF."""
    kind = draw(st.sampled_from(["garbage", "deep", "empty_json", "list", "wrong_types", "binary"]))
    if kind == "garbage":
        return b"{not json"
    if kind == "deep":
        return b"[" * 100_000 + b"]" * 100_000
    if kind == "empty_json":
        return b"{}"
    if kind == "list":
        return b"[1, 2, 3]"
    if kind == "wrong_types":
        return json.dumps({"name": 3, "links": "x", "joints": {"a": None}}).encode()
    return draw(st.binary(min_size=1, max_size=64))
