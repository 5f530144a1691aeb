"""config/config_paths.py: the keys that hold paths come from the schema, and each is made
absolute against the config file's folder (``~`` expanded) before validation."""

from __future__ import annotations

import typing
from pathlib import Path
from typing import Any, Literal

import pytest
import yaml

from conftest import CONFIGS, SCARA_MOTORS, SCARA_URDF
from voltarm.config import load_config
from voltarm.config.config_paths import path_keys, resolve_paths
from voltarm.config.loader import set_key
from voltarm.config.schema import ConfigPath, ExperimentConfig
from voltarm.validation import StrictModel


def _experiment() -> dict[str, Any]:
    """scara_sim1 with its files given as absolute paths, 0.01 s long."""
    raw = yaml.safe_load((CONFIGS / "scara_sim1.yaml").read_text())
    raw["robot"]["urdf"] = str(SCARA_URDF)
    raw["motors"] = str(SCARA_MOTORS)
    raw["duration"] = 0.01
    return typing.cast(dict[str, Any], raw)


def _read(config: Any, key: str) -> Any:
    """The validated value of a dotted key (``a.b[]``: the first item of the list ``a.b``)."""
    node = config
    for part in key.removesuffix("[]").split("."):
        node = getattr(node, part)
    return node[0] if key.endswith("[]") else node


def test_every_path_key_of_the_schema_is_relative_to_the_config_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    keys = path_keys(ExperimentConfig)
    assert keys, "the schema declares no path"
    assert {"robot.urdf", "motors", "motors.file", "robot.package_dirs[]"} <= set(keys), keys
    folder = tmp_path / "experiments"
    folder.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # a path relative to the working folder would land here
    for key in keys:
        # a list of paths at the end only: a path inside a list of sections or a mapping would
        # need a whole section here; extend this test when the schema has one
        assert "[]" not in key.removesuffix("[]") and ".*" not in key, key
        for given, expected in (
            ("files/thing", (folder / "files" / "thing").resolve()),
            ("~/thing", Path.home() / "thing"),
            (str(tmp_path / "absolute"), tmp_path / "absolute"),
        ):
            raw = _experiment()
            value: Any = [given] if key.endswith("[]") else given
            set_key(raw, key.removesuffix("[]"), value)
            path = folder / "exp.yaml"
            path.write_text(yaml.safe_dump(raw))
            loaded = load_config(path)
            assert _read(loaded.config, key) == expected, (key, given)


class _File(StrictModel):
    type: Literal["file"]
    where: ConfigPath


class _Name(StrictModel):
    type: Literal["name"]
    where: str


class _Nested(StrictModel):
    files: list[ConfigPath]
    by_name: dict[str, ConfigPath]
    source: ConfigPath | _File | None
    items: list[_File | _Name]
    text: str


class _Top(StrictModel):
    nested: _Nested
    maybe: ConfigPath | None


def test_a_new_path_key_is_found_and_resolved_from_its_annotation(tmp_path: Path) -> None:
    assert path_keys(_Top) == (
        "nested.files[]", "nested.by_name.*", "nested.source", "nested.source.where",
        "nested.items[].where", "maybe",
    )  # fmt: skip
    raw: dict[str, Any] = {
        "nested": {
            "files": ["a", "~/b"],
            "by_name": {"x": "c"},
            "source": {"type": "file", "where": "d"},
            "items": [{"type": "file", "where": "e"}, {"type": "name", "where": "f"}],
            "text": "g",
        },
        "maybe": "h",
    }
    resolve_paths(raw, _Top, tmp_path)
    base = tmp_path.resolve()
    nested = raw["nested"]
    assert nested["files"] == [str(base / "a"), str(Path.home() / "b")]
    assert nested["by_name"] == {"x": str(base / "c")}
    assert nested["source"] == {"type": "file", "where": str(base / "d")}
    # the member the type tag names: a name is not a path
    assert nested["items"] == [{"type": "file", "where": str(base / "e")},
                               {"type": "name", "where": "f"}]  # fmt: skip
    assert nested["text"] == "g" and raw["maybe"] == str(base / "h")
    _Top.model_validate(raw)
    one: dict[str, Any] = {"nested": {"source": "i"}}
    resolve_paths(one, _Top, tmp_path)
    assert one["nested"]["source"] == str(base / "i")
