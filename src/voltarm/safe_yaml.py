"""Reading YAML and JSON that voltarm did not write itself, with limits on their shape.

Every YAML or JSON input (experiments, ``--set`` values, motor tables, study specs, scenario
files, a run folder's ``config.yaml``, ``summary.json`` and metadata, cache entries, journals)
is read here, so that a hostile file is refused in one line instead of hanging, exhausting
memory or raising a ``RecursionError``:

- **Aliases** (YAML): the size of the document with every alias expanded is counted while it is
  composed and refused beyond :data:`MAX_NODES`. A 1 kB "billion laughs" file expands to 10^9
  nodes: it is refused after reading it once, before anything walks the shared nodes. An alias
  of a node that is still being composed (a document that contains itself) is refused too.
- **Depth**: nesting deeper than :data:`MAX_DEPTH` (counted with aliases expanded) is refused
  without recursing further. No input of voltarm nests deeper than about 6.
- **Duplicate keys** (YAML and JSON): refused with the key and its two lines (PyYAML and
  ``json`` keep the last silently).
- **Size**: a text longer than :data:`MAX_BYTES` is refused before it is parsed.

The YAML loader is PyYAML's pure-Python ``SafeLoader`` (no object construction from tags),
whose composer is extended with the counts above.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from voltarm.errors import ConfigError, VoltarmError

#: The deepest nesting accepted. An experiment nests about 6 levels (a disturbance's per-joint
#: list in its section), a resolved config, metadata or a journal line no more.
MAX_DEPTH = 64
#: The most nodes a YAML document may hold once its aliases are expanded. PyYAML composes
#: about 30 000 nodes a second; an experiment has a few hundred, a 3 x 1000 sweep grid 3000,
#: 25 000 waypoints 100 000 (a few seconds to read).
MAX_NODES = 200_000
#: The longest text read as YAML or JSON [characters]: 25 000 waypoints are about 1 MB, and
#: PyYAML scans about a megabyte a second.
MAX_BYTES = 2_000_000

_MERGE = "tag:yaml.org,2002:merge"


class _Refused(yaml.YAMLError):
    """A document refused for its shape (carries a one-line reason and a mark)."""

    def __init__(self, reason: str, mark: Any = None) -> None:
        self.reason = reason
        self.mark = mark
        super().__init__(reason)


#: What PyYAML's constructors raise (beside ``YAMLError``) on a value their tag cannot take.
_CONSTRUCTION_ERRORS = (ValueError, TypeError, AttributeError, KeyError, IndexError,
                        OverflowError)  # fmt: skip


def _bad_value(node: Node) -> str:
    tag = str(node.tag).replace("tag:yaml.org,2002:", "!!")
    value = node.value if isinstance(node, ScalarNode) else f"a {type(node).__name__}"
    return f"{str(value)[:40]!r} is not a valid {tag} value"


class LimitedLoader(yaml.SafeLoader):
    """PyYAML's ``SafeLoader`` that refuses duplicate keys, recursive aliases, nesting deeper
    than ``max_depth`` and documents of more than ``max_nodes`` nodes with aliases expanded."""

    max_depth = MAX_DEPTH
    max_nodes = MAX_NODES

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        #: id of every composed node -> (nodes with aliases expanded, depth with aliases
        #: expanded); a node is in it once it is complete.
        self._shape: dict[int, tuple[int, int]] = {}

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            target = self.anchors.get(event.anchor)
            if target is not None and id(target) not in self._shape:
                raise _Refused(
                    f"alias *{event.anchor} refers to a node that contains it (a document "
                    "cannot contain itself)",
                    event.start_mark,
                )
            return super().compose_node(parent, index)
        self._depth += 1
        if self._depth > self.max_depth:
            raise _Refused(
                f"nested deeper than {self.max_depth} levels", self.peek_event().start_mark
            )
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        if node is not None:
            self._measure(node)
        return node

    def _measure(self, node: Node) -> None:
        """Record the node's expanded size and depth (its children are complete)."""
        if isinstance(node, SequenceNode):
            children = list(node.value)
        elif isinstance(node, MappingNode):
            children = [item for pair in node.value for item in pair]
        else:
            children = []
        size, depth = 1, 1
        for child in children:
            child_size, child_depth = self._shape[id(child)]
            size += child_size
            depth = max(depth, child_depth + 1)
        if size > self.max_nodes:
            raise _Refused(
                f"more than {self.max_nodes} nodes once its aliases are expanded (an alias bomb?)",
                node.start_mark,
            )
        if depth > self.max_depth:
            raise _Refused(
                f"nested deeper than {self.max_depth} levels once its aliases are expanded",
                node.start_mark,
            )
        self._shape[id(node)] = (size, depth)

    def construct_object(self, node: Node, deep: bool = False) -> Any:
        """PyYAML's construction, with a value its tag cannot take (``!!timestamp "x"``,
        ``!!float "x"``, ``!!bool "x"``) refused in one line instead of raising Python's own
        errors from inside PyYAML."""
        try:
            return super().construct_object(node, deep)
        except yaml.YAMLError:
            raise
        except _CONSTRUCTION_ERRORS:
            raise _Refused(_bad_value(node), node.start_mark) from None

    def compose_mapping_node(self, anchor: Any) -> MappingNode:
        node: MappingNode = super().compose_mapping_node(anchor)
        seen: dict[Any, Node] = {}
        for key_node, _ in node.value:
            if not isinstance(key_node, ScalarNode) or key_node.tag == _MERGE:
                continue  # a list or mapping as a key is refused by the constructor
            constructor = self.yaml_constructors.get(key_node.tag)
            try:
                key = constructor(self, key_node) if constructor else key_node.value
            except _CONSTRUCTION_ERRORS:
                raise _Refused(_bad_value(key_node), key_node.start_mark) from None
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:  # not hashable: the constructor refuses it
                continue
            if first is not key_node:
                raise _Refused(
                    f"duplicate key {key!r} (first at line {first.start_mark.line + 1})",
                    key_node.start_mark,
                )
        return node


def _where(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "mark", None) or getattr(exc, "problem_mark", None)
    if mark is None:
        if isinstance(exc, yaml.reader.ReaderError):  # a character the reader refuses
            return f" at character {exc.position + 1}"
        return ""
    return f" at line {mark.line + 1}, column {mark.column + 1}"


def yaml_reason(exc: yaml.YAMLError) -> str:
    """One line saying what is wrong with a YAML text, and where."""
    if isinstance(exc, _Refused):
        return exc.reason + _where(exc)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    context = getattr(exc, "context", None)
    text = f"{context}: {problem}" if context else str(problem)
    return " ".join(text.split()) + _where(exc)


def load_yaml(
    text: str,
    source: str,
    error: Callable[[str], VoltarmError] = ConfigError,
) -> Any:
    """Parse one YAML document with the limits of this module.

    Args:
        text: The document.
        source: What it is, for the message (a file name, ``--set KEY``).
        error: The exception to raise (given the one-line message).

    Raises:
        VoltarmError: ``error(message)``: not valid YAML, or refused for its shape.
    """
    if len(text) > MAX_BYTES:
        raise error(
            f"{source}: {len(text)} characters, more than the {MAX_BYTES} voltarm reads as YAML"
        )
    try:  # the reader refuses unprintable characters (a NUL, say) as the loader is made
        loader = LimitedLoader(text)
    except yaml.YAMLError as exc:
        raise error(f"{source}: not valid YAML: {yaml_reason(exc)}") from None
    try:
        return loader.get_single_data()
    except _Refused as exc:
        raise error(f"{source}: {yaml_reason(exc)}") from None
    except yaml.YAMLError as exc:
        raise error(f"{source}: not valid YAML: {yaml_reason(exc)}") from None
    except _CONSTRUCTION_ERRORS as exc:  # raised by a constructor outside construct_object
        raise error(f"{source}: not valid YAML: {' '.join(str(exc).split())[:200]}") from None
    except RecursionError:  # pragma: no cover - the depth limit comes first
        raise error(f"{source}: nested too deeply") from None
    finally:
        loader.dispose()


def nesting_depth(value: Any, limit: int = MAX_DEPTH) -> int:
    """The nesting depth of lists and dicts in ``value`` (a scalar is 0), counted without
    recursion and without walking a shared container twice; stops once it exceeds ``limit``
    (returning ``limit + 1``), and a container that contains itself counts as too deep."""
    best = 0
    seen: dict[int, int] = {}
    stack: list[tuple[Any, int]] = [(value, 1)]
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, dict | list | tuple):
            continue
        if depth > limit:
            return limit + 1
        if seen.get(id(node), 0) >= depth:
            continue
        seen[id(node)] = depth
        best = max(best, depth)
        children = node.values() if isinstance(node, dict) else node
        stack.extend((child, depth + 1) for child in children)
    return best


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r}")
        out[key] = value
    return out


def load_json(
    text: str | bytes,
    source: str,
    error: Callable[[str], VoltarmError] = ConfigError,
) -> Any:
    """Parse JSON with the limits of this module (size, depth, duplicate keys).

    Raises:
        VoltarmError: ``error(message)``: not valid JSON, or refused for its shape.
    """
    if len(text) > MAX_BYTES:
        raise error(
            f"{source}: {len(text)} characters, more than the {MAX_BYTES} voltarm reads as JSON"
        )
    try:
        value = json.loads(text, object_pairs_hook=_pairs)
    except RecursionError:
        raise error(f"{source}: nested deeper than {MAX_DEPTH} levels") from None
    except (ValueError, UnicodeDecodeError) as exc:
        reason = " ".join(str(exc).split())
        raise error(f"{source}: not valid JSON: {reason}") from None
    if nesting_depth(value) > MAX_DEPTH:
        raise error(f"{source}: nested deeper than {MAX_DEPTH} levels")
    return value
