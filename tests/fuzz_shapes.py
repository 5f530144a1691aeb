"""Hypothesis strategies that generate *shapes* of hostile input, not only values (issue 18,
item 9), for ``tests/test_fuzz_shapes.py``:

- :func:`yaml_text`: a document (a config, a study spec, a motor table, a scenario file, a run
  folder's ``config.yaml``) emitted as YAML text from a tree that may hold anchors and aliases
  (up to alias bombs), deep nesting, duplicate keys, keys of every type (numbers, booleans,
  null, sequences, mappings), merge keys and tags (with values their tag cannot take), or a
  whole document of another shape (a stream of documents, a bare scalar, a list, nothing);
- :func:`urdf_text`: a robot description from scratch: a joint graph (chains, trees, cycles,
  links with two parents, a second root, joints naming missing links, joint names used twice),
  joint types (known, unknown, misspelt), limits and effort limits (0, negative, 1e308, NaN,
  missing), axes, mimics, inertias (missing, zero, negative, not positive definite,
  non-finite), mesh paths (relative, missing, absolute, ``file://``, ``package://`` climbing
  out, ``../`` to a file that exists outside the URDF's folder, a link to a system file) and a
  robot name that carries markup.

Every strategy returns plain data (text) and the *labels* of the shapes it drew, which the
tests record (``VOLTARM_FUZZ_REPORT``) to count what a run generated.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from hypothesis import strategies as st

#: What a shared page must never run: each payload, if its script ran, would set the page's
#: title to this marker (written so that the marker itself appears only if the script ran).
XSS = "XSSMARK"
_RUN = "document.title='XSS'+'MARK'"
PAYLOADS = [
    f"</title></div></script><script>{_RUN}</script>",
    f'"><img src=x onerror="{_RUN}">',
    f'</script><svg onload="{_RUN}">',
]
#: Raw (unescaped) forms of the payloads: none may appear in an HTML page.
RAW_MARKUP = ["<script>document.title", "<img src=x onerror", "<svg onload"]
#: In a page that holds a payload in any encoding, this is found (then it is opened in Chromium).
PAYLOAD_TRACE = "'XSS'"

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


KEY_SHAPES = [0, 1.5, True, None, -7, "", "duration", 2**70]
TAGS = ["!!binary", "!!set", "!!timestamp", "!!python/object:os.system",
        "!!python/object/apply:os.system", "!!python/name:os.system", "!!str", "!!float", "!!int",
        "!!bool", "!!null", "!!omap", "!!pairs", "!!map", "!!seq", "!custom",
        "!<tag:yaml.org,2002:int>"]  # fmt: skip
TAG_VALUES = ["aGVsbG8=", "@@", "2020-01-01", "2020-13-45", "1e3", "x", "",
              "99999999999999999999999"]  # fmt: skip
#: Whole documents of another shape than the one expected.
DOCUMENTS = ["", "~", "42", "[1, 2]", '"text"', "a: 1\n---\nb: 2\n", "---\n...\n", "- - - -",
             "\t: x", "\ufeffa: 1", "a: 'unterminated", "{a: 1", "%YAML 9.9\n--- 1",
             "!!python/object/apply:os.system ['touch pwned']",
             "a: !!python/object/apply:subprocess.call [[touch, pwned]]"]  # fmt: skip


@st.composite
def _shape(draw: st.DrawFn, anchors: list[str]) -> tuple[Node, str]:
    """A hostile value shape and its label."""
    kind = draw(st.sampled_from(["deep", "bomb", "alias", "tag", "seqkey", "mapkey", "merge"]))
    if kind == "deep":
        depth = draw(st.sampled_from([50, 65, 400, 3000, 20000]))
        return Node("deep", (depth, draw(st.sampled_from(["[", "{a: "])))), f"deep:{depth}"
    if kind == "bomb":
        return Node("bomb", (draw(st.integers(2, 12)), draw(st.integers(2, 12)))), "bomb"
    if kind == "alias" and anchors:
        return Node("alias", draw(st.sampled_from(anchors))), "alias"
    if kind == "tag":
        tag, value = draw(st.sampled_from(TAGS)), draw(st.sampled_from(TAG_VALUES))
        return Node("scalar", value, tag=tag), f"tag:{tag}={value!r}"
    if kind == "seqkey":
        return Node("map", [(Node("seq", [Node("scalar", 1)]), Node("scalar", 1))]), "seqkey"
    if kind == "mapkey":
        key = Node("map", [(Node("scalar", "a"), Node("scalar", 1))])
        return Node("map", [(key, Node("scalar", 1))]), "mapkey"
    target = draw(st.sampled_from(anchors)) if anchors else None
    if target is None:
        return Node("scalar", draw(st.sampled_from([None, 0, "x"]))), "scalar"
    return Node("map", [(Node("scalar", "<<"), Node("alias", target))]), "merge"


def _containers(node: Node) -> list[Node]:
    out = [node] if node.kind in ("map", "seq") else []
    items = node.value if node.kind == "seq" else [v for _, v in node.value] \
        if node.kind == "map" else []  # fmt: skip
    for child in items:
        out.extend(_containers(child))
    return out


@st.composite
def yaml_text(draw: st.DrawFn, base: Any) -> tuple[str, list[str]]:
    """``base`` (a plain document) emitted as YAML after one to three structural changes
    (anchors and aliases, alias bombs, deep nesting, duplicate keys, keys of other types, merge
    keys, tags), or, one time in twelve, a whole document of another shape; and the labels."""
    if draw(st.integers(0, 11)) == 0:
        doc = draw(st.sampled_from(DOCUMENTS))
        return doc, [f"yaml:document:{doc[:24]!r}"]
    root = to_node(base)
    anchors: list[str] = []
    labels: list[str] = []
    for step in range(draw(st.integers(1, 3))):
        node = draw(st.sampled_from(_containers(root)))
        op = draw(st.sampled_from(["anchor", "replace", "duplicate", "keytype", "add"]))
        items = node.value
        if not items:
            continue
        i = draw(st.integers(0, len(items) - 1))
        if op == "anchor":  # a valid shape: an anchored subtree used again elsewhere
            target = items[i][1] if node.kind == "map" else items[i]
            target.anchor = f"a{step}"
            anchors.append(target.anchor)
            labels.append("yaml:anchor")
            continue
        if op == "duplicate" and node.kind == "map":
            shape, label = draw(_shape(anchors)) if draw(st.booleans()) else \
                (Node("scalar", 0), "scalar")  # fmt: skip
            items.append((Node("scalar", items[i][0].value), shape))
            labels.append(f"yaml:duplicate+{label}")
            continue
        if op == "keytype" and node.kind == "map":
            key = draw(st.sampled_from(KEY_SHAPES))
            items[i] = (Node("scalar", key), items[i][1])
            labels.append(f"yaml:key:{type(key).__name__}")
            continue
        shape, label = draw(_shape(anchors))
        labels.append(f"yaml:{label}")
        if op == "replace":
            items[i] = (items[i][0], shape) if node.kind == "map" else shape
        elif node.kind == "map":
            items.append((Node("scalar", draw(st.sampled_from(["x", "robot", "motors"]))), shape))
        else:
            items.append(shape)
    return emit(root), labels or ["yaml:unchanged"]


# --- URDF shapes ------------------------------------------------------------------------------

JOINT_TYPES = ["revolute", "revolute", "continuous", "prismatic", "fixed", "floating", "planar",
               "spherical", "", "hinge", "REVOLUTE"]  # fmt: skip
#: Mesh paths; the test writes the URDF into ``in/arm/`` beside ``part.stl``, ``link.stl`` (a
#: link to a file outside the work folder) and ``loop.stl`` (a link to itself), with
#: ``in/part.stl`` outside its folder; ``@IN@`` is ``in/``'s absolute path.
MESHES = ["part.stl", "missing.stl", "/etc/passwd", "file:///etc/hostname",
          "package://../../../../etc/passwd", "package://nopkg/x.stl", "../part.stl",
          "sub/../../part.stl", "@IN@/part.stl", "file://@IN@/part.stl", "link.stl", "",
          "loop.stl",
          "part.stl&#0;.txt"]  # fmt: skip
NUMBERS = ["1", "0", "-1", "1e308", "nan", "inf", "-0", "abc", "1e-300"]
EFFORTS = ["50", "50", "50", "0", "-5", "1e308", "1e-300", "nan", "1e12", None]
INERTIALS = ["good", "good", "good", "none", "zero_mass", "zero_inertia", "negative", "not_pd",
             "garbage"]  # fmt: skip


def _inertial(kind: str, garbage: list[str]) -> str:
    if kind == "none":
        return ""
    mass, d = "1.0", ["0.01", "0.01", "0.01"]
    if kind == "negative":
        mass = "-1.0"
    elif kind == "zero_mass":
        mass = "0"
    elif kind == "zero_inertia":
        d = ["0", "0", "0"]
    elif kind == "not_pd":
        d = ["0.01", "0.01", "1.0"]  # violates the triangle inequality
    elif kind == "garbage":
        mass, d = garbage[0], garbage[1:]
    return (f'<inertial><mass value="{mass}"/><origin xyz="0 0 0.1"/><inertia ixx="{d[0]}" '
            f'iyy="{d[1]}" izz="{d[2]}" ixy="0" ixz="0" iyz="0"/></inertial>')  # fmt: skip


#: The shapes a URDF may have wrong; in a "one" URDF only one of them is (so that most of it
#: is a working arm and the hostile part reaches the commands beyond parsing).
CATEGORIES = ["mesh", "missing_link", "inertial", "link_twice", "graph", "joint_type", "limit",
              "effort", "axis", "mimic", "joint_twice", "name"]  # fmt: skip


class _Pick:
    """Draws a shape of a category freely, or its good one. ``hostile`` None: every category
    anywhere; else only that category, at one place (link or joint ``where``)."""

    def __init__(self, draw: st.DrawFn, hostile: str | None, where: int, labels: list[str]
                 ) -> None:  # fmt: skip
        self.draw, self.hostile, self.where, self.labels = draw, hostile, where, labels
        self.at: int | None = None  # the link or joint being drawn

    def free(self, category: str) -> bool:
        return self.hostile is None or (self.hostile == category and self.at in (None, self.where))

    def __call__(self, category: str, good: Any, options: list[Any]) -> Any:
        return self.draw(st.sampled_from(options)) if self.free(category) else good

    def chance(self, category: str, one_in: int) -> bool:
        """True one time in ``one_in`` (always at the one hostile place)."""
        if self.hostile is not None:
            return self.free(category)
        return self.draw(st.integers(0, one_in - 1)) == 0


def _links(pick: _Pick, links: list[str]) -> list[str]:
    body = []
    for i, name in enumerate(links):
        pick.at = i
        geometry = ""
        if pick.chance("mesh", 4):
            mesh = pick("mesh", "part.stl", MESHES)
            pick.labels.append(f"urdf:mesh:{mesh or 'empty'}")
            geometry = f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>'
        if name != "l0" and pick.chance("missing_link", 10):
            pick.labels.append(f"urdf:missing_link:{name}")
            continue  # a missing link (joints may still name it)
        kind = pick("inertial", "good", INERTIALS) if name not in ("l0", "tool0") else "none"
        if kind != "good" and name not in ("l0", "tool0"):
            pick.labels.append(f"urdf:inertial:{kind}")
        garbage = [pick("inertial", "1", NUMBERS) for _ in range(4)]
        body.append(f'<link name="{name}">{_inertial(kind, garbage)}{geometry}</link>')
    pick.at = None
    if pick.chance("link_twice", 10) and body:
        body.append(body[-1])
        pick.labels.append("urdf:link_twice")
    return body


LIMITS = ["-1", "1", "0", "nan", "5", "-5"]
GRAPHS = ["chain"] * 6 + ["tree", "cycle", "self", "missing", "root", "two_parents"]


def _joint(pick: _Pick, j: int, links: list[str]) -> str:
    pick.at = j
    graph = pick("graph", "chain", GRAPHS)
    parent, child = {
        "chain": (links[j - 1], links[j]),
        "tree": (links[pick.draw(st.integers(0, j - 1))], links[j]),
        "cycle": (links[-1], links[j]), "self": (links[j], links[j]),
        "missing": ("nowhere", links[j]), "root": ("second_root", links[j]),
        "two_parents": (links[j - 1], links[max(j - 1, 1)]),
    }[graph]  # fmt: skip
    if graph not in ("chain", "tree"):
        pick.labels.append(f"urdf:graph:{graph}")
    kind = pick("joint_type", pick.draw(st.sampled_from(["revolute", "continuous", "prismatic"])),
                JOINT_TYPES) if links[j] != "tool0" else "fixed"  # fmt: skip
    if kind not in ("revolute", "continuous", "prismatic", "fixed"):
        pick.labels.append(f"urdf:joint_type:{kind or 'empty'}")
    limit = ""
    if not pick.chance("limit", 5):
        lo, hi = (pick("limit", good, LIMITS) for good in ("-1", "1"))
        effort = pick("effort", "50", EFFORTS)
        if effort != "50":
            pick.labels.append(f"urdf:effort:{effort}")
        if (lo, hi) != ("-1", "1"):
            pick.labels.append(f"urdf:limit:{lo}:{hi}")
        effort_attr = "" if effort is None else f' effort="{effort}"'
        limit = f'<limit lower="{lo}" upper="{hi}"{effort_attr} velocity="2"/>'
    else:
        pick.labels.append("urdf:limit:none")
    good_axis = ["0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0"][(j - 1) % 5]  # z, then elbows
    axis = pick("axis", good_axis, ["0 0 1", "0 1 0", "1 0 0", "0 0 0", "nan 0 1", "a b c"])
    if axis not in ("0 0 1", "0 1 0", "1 0 0"):
        pick.labels.append(f"urdf:axis:{axis}")
    origin = "0 0 0.1" if j == 1 else "0.25 0 0"  # a base, then links along x
    mimic = '<mimic joint="j1"/>' if j > 1 and pick.chance("mimic", 10) else ""
    name = "j1" if j > 1 and pick.chance("joint_twice", 15) else f"j{j}"
    if mimic or name != f"j{j}":
        pick.labels.append("urdf:mimic" if mimic else "urdf:joint_twice")
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{origin}"/><axis xyz="{axis}"/>{limit}'
            f"{mimic}</joint>")  # fmt: skip


@st.composite
def urdf_text(draw: st.DrawFn) -> tuple[str, list[str], list[str]]:
    """A URDF, its link names and the labels of its shapes: half of them "wild" (every part
    may be wrong), half with one category of shape wrong in an arm otherwise good."""
    n = draw(st.integers(2, 6)) if draw(st.integers(0, 3)) == 0 else draw(st.integers(4, 6))
    links = [f"l{i}" for i in range(n)] + ["tool0"]
    labels: list[str] = []
    hostile = None if draw(st.booleans()) else draw(st.sampled_from(CATEGORIES))
    labels.append(f"urdf:mode:{'wild' if hostile is None else 'one'}")
    pick = _Pick(draw, hostile, draw(st.integers(0, n)), labels)
    body = _links(pick, links)
    body += [_joint(pick, j, links) for j in range(1, len(links))]
    pick.at = None
    name = pick("name", "arm", ["arm", "arm", PAYLOADS[0], PAYLOADS[1], PAYLOADS[2], "a&b"])
    if name in PAYLOADS:
        labels.append("urdf:name:markup")
    robot = name.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")
    text = f'<?xml version="1.0"?>\n<robot name="{robot}">' + "".join(body) + "</robot>\n"
    return text, links, labels
