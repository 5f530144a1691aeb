"""The scenarios of a robust tuning (``--scenario``): every trial runs once per scenario, each
run its own Dask task, and scores the worst (or the mean) of their values."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from voltarm.errors import ConfigError
from voltarm.safe_yaml import load_yaml
from voltarm.validation import read_text


def _split_top(text: str) -> list[str]:
    """Split at the commas outside brackets and braces."""
    parts, depth, current = [], 0, ""
    for ch in text:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    return [p.strip() for p in parts if p.strip()]


def parse_scenarios(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Scenarios from ``--scenario`` items: ``KEY=VALUE,KEY=VALUE`` (values are YAML; named
    ``s1``, ``s2``, ... in order) or a YAML file of ``name: {key: value}``. None: one scenario,
    ``nominal``, without updates.

    Raises:
        ConfigError: On a malformed item or file, or a repeated name.
    """
    out: dict[str, dict[str, Any]] = {}

    def add(name: str, updates: dict[str, Any], where: str) -> None:
        if name in out:
            raise ConfigError(f"{where}: scenario {name!r} given twice")
        out[name] = updates

    for i, item in enumerate(items, start=1):
        path = Path(item)
        if path.suffix in (".yaml", ".yml"):
            if not path.is_file():
                raise ConfigError(f"--scenario {item!r}: scenario file not found")
            raw = load_yaml(read_text(path, "scenario file"), str(path))
            if not isinstance(raw, dict) or not all(isinstance(v, dict) for v in raw.values()):
                raise ConfigError(
                    f"{path}: a scenario file is a mapping name -> {{key.path: value, ...}}"
                )
            for name, updates in raw.items():
                for key in (name, *updates):
                    if not isinstance(key, str):
                        raise ConfigError(
                            f"{path}: {key!r} is not a name: scenario names and their keys "
                            "are text (quote a number)"
                        )
                add(name, dict(updates), str(path))
            continue
        inline: dict[str, Any] = {}
        for assignment in _split_top(item):
            if "=" not in assignment:
                raise ConfigError(
                    f"--scenario {item!r}: {assignment!r} is not KEY=VALUE "
                    "(a scenario is KEY=VALUE,KEY=VALUE,... or a .yaml file)"
                )
            key, text = assignment.split("=", 1)
            inline[key.strip()] = load_yaml(text, f"--scenario {key.strip()}: {text[:40]!r}")
        add(f"s{i}", inline, f"--scenario {item!r}")
    return out or {"nominal": {}}
