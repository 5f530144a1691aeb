"""The parts behind the hostile-input refusals, in-process: the limited YAML and JSON loaders,
the validation walk over shared nodes, the magnitude rule, the motor table's types, the lazy
sweep points and the journal repair."""

from __future__ import annotations

import contextlib
import itertools
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from voltarm.actuators import MotorBank
from voltarm.errors import ConfigError, MotorParameterError, TuneError
from voltarm.safe_yaml import MAX_DEPTH, MAX_NODES, load_json, load_yaml, nesting_depth
from voltarm.studies.points import GridPoints, RandomPoints
from voltarm.studies.tune_journal import repair_journal
from voltarm.validation import StrictModel, out_of_range


@contextlib.contextmanager
def _hang_guard(seconds: int = 20) -> Iterator[None]:
    """Fail (instead of hanging the suite) if the block runs longer than ``seconds``."""

    def expired(*_: Any) -> None:
        raise AssertionError(f"still running after {seconds} s: an exponential walk?")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _nested(depth: int) -> str:
    return "[" * depth + "]" * depth


def test_yaml_within_the_limits_reads_as_pyyaml_does() -> None:
    text = (
        "base: &b {R: 1.6, L: [1, 2, 3]}\n"
        "copy: *b\n"
        "merged:\n  <<: *b\n  R: 2.0\n"  # a merge key and the key it overrides: not duplicates
        f"deep: {_nested(MAX_DEPTH - 1)}\n"
        "when: 2024-01-02\n"
    )
    assert load_yaml(text, "x") == yaml.safe_load(text)


@pytest.mark.parametrize(
    "text, needle",
    [
        ("a: " + _nested(MAX_DEPTH) + "\n", "nested deeper than 64"),
        ("a: " + _nested(100_000) + "\n", "nested deeper than 64"),
        ("a:\n" + "".join(" " * (i + 1) + "a:\n" for i in range(200)), "nested deeper than 64"),
        # 80 lists of one element, each an alias of the one before: depth 80 expanded
        ("".join(f"l{i}: &l{i} [{f'*l{i - 1}' if i else 1}]\n" for i in range(80)), "deeper"),
        ("R: 1\nL: 2\nR: 3\n", "duplicate key 'R' (first at line 1) at line 3"),
        ("{1: a, 0x1: b}", "duplicate key 1"),
        ("a: &a [1, *a]", "contains it"),
        ("a: [1, 2", "not valid YAML"),
        # characters the reader refuses as the loader is made (found by the fuzzer: a raw
        # yaml.ReaderError before), named with their place
        ("name: sim1\x00\n", "unacceptable character #x0000: special characters are not allowed"),
        ("a: 1\nb: \x07\n", "#x0007: special characters are not allowed at character 9"),
    ],
)
def test_yaml_beyond_the_limits_is_refused_in_one_line(text: str, needle: str) -> None:
    with _hang_guard(), pytest.raises(ConfigError) as info:
        load_yaml(text, "input.yaml")
    message = str(info.value)
    assert needle in message and message.startswith("input.yaml: ") and "\n" not in message


def test_an_alias_bomb_is_refused_while_it_is_read() -> None:
    lines = ["a0: &a0 [" + ", ".join(["x"] * 9) + "]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    text = "\n".join(lines)
    assert len(text) < 1000  # 9^10 = 3.5e9 nodes once expanded
    with _hang_guard(), pytest.raises(ConfigError, match="aliases are expanded"):
        load_yaml(text, "bomb.yaml")
    # the same shape below the limit (9^3 nodes) is read as PyYAML reads it
    small = "\n".join(lines[:3])
    assert MAX_NODES > 9**3
    assert load_yaml(small, "small.yaml") == yaml.safe_load(small)


@pytest.mark.parametrize(
    "text, needle",
    [
        (_nested(MAX_DEPTH + 1), "nested deeper than 64"),
        (_nested(200_000), "nested deeper than 64"),
        ('{"a": 1, "a": 2}', "duplicate key 'a'"),
        ('{"a": ', "not valid JSON"),
        (b"\xff\xfe{}", "not valid JSON"),
    ],
)
def test_json_beyond_the_limits_is_refused_in_one_line(text: str | bytes, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        load_json(text, "x.json")


def test_nesting_depth_walks_shared_and_cyclic_containers_once() -> None:
    shared: list[Any] = [1]
    for _ in range(60):
        shared = [shared, shared]  # 2^60 leaves once expanded
    with _hang_guard():
        assert nesting_depth(shared) == 61
    cyclic: list[Any] = []
    cyclic.append(cyclic)
    assert nesting_depth(cyclic) > MAX_DEPTH


class _Free(StrictModel):
    value: Any = None
    numbers: tuple[float, ...] = ()
    flag: bool = False


def test_the_validation_walk_visits_a_shared_node_once() -> None:
    shared: Any = [1.0]
    for _ in range(60):
        shared = {"a": shared, "b": [shared, shared]}  # 3^60 paths to the leaf
    with _hang_guard():
        assert _Free.model_validate({"value": shared}).value is shared
    poisoned: Any = [1e300]
    for _ in range(12):  # (pydantic's message shows the input: kept small)
        poisoned = [poisoned, poisoned]
    with _hang_guard(), pytest.raises(ValueError, match="out of range"):
        _Free.model_validate({"value": poisoned})


@pytest.mark.parametrize(
    "value, bad",
    [
        (0.0, False), (-0.0, False), (1e-100, False), (-1e100, False), (3, False),
        (1e-101, True), (-1e101, True), (10**400, True), (5e-324, True),
        (float("nan"), False), (float("inf"), False), (True, False), ("1e300", False),
    ],
)  # fmt: skip
def test_the_magnitude_rule(value: Any, bad: bool) -> None:
    assert out_of_range(value) is bad  # non-finite numbers and text are other checks' to refuse


def test_a_string_number_is_checked_after_its_conversion() -> None:
    with pytest.raises(ValueError, match=r"numbers\n  1e\+300 is out of range"):
        _Free.model_validate({"numbers": [1.0, "1e300"]})  # YAML 1.1 reads 1e300 as text
    with pytest.raises(ValueError, match="a boolean"):
        _Free.model_validate({"numbers": [1.0, True]})


def test_a_motor_table_refuses_booleans_other_keys_and_absurd_values() -> None:
    names = ["j1", "j2"]
    table = {"R": 1.6, "L": 4.8e-3, "Kb": 0.26, "Km": 0.26, "J": 2e-4, "B": 1e-3, "r": 0.01,
             "v_max": 40.0}  # fmt: skip
    assert MotorBank.from_mapping(table, names).R.tolist() == [1.6, 1.6]
    assert MotorBank.from_mapping({**table, "L": "1e-3"}, names).L.tolist() == [1e-3, 1e-3]
    bad_changes: list[tuple[dict[Any, Any], str]] = [
        ({"R": True}, "True is not a number"),
        ({"R": [1.6, False]}, "False is not a number"),
        ({"R": [[1.6], [1.6]]}, "not a number"),
        ({"Kb": 1e308}, "out of range"),
        ({"L": 1e-300}, "out of range"),
        ({1: 2.0}, "not a parameter name"),
    ]
    for change, needle in bad_changes:
        with pytest.raises(MotorParameterError, match=needle):
            MotorBank.from_mapping({**table, **change}, names)


def test_grid_points_are_the_product_counted_and_indexed_lazily() -> None:
    grid: dict[str, list[Any]] = {"a": [1, 2, 3], "b": ["x", "y"], "c": [0.5, {"k": 1}]}
    points = GridPoints(grid)
    expected = [dict(zip(grid, combo, strict=True)) for combo in itertools.product(*grid.values())]
    assert list(points) == expected
    assert [points[i] for i in range(len(points))] == expected
    assert points[-1] == expected[-1] and points[2:5] == expected[2:5]
    with pytest.raises(IndexError):
        points[len(expected)]
    huge = GridPoints({k: list(range(1000)) for k in "xyz"})
    assert len(huge) == 10**9
    assert huge[123_456_789] == {"x": 123, "y": 456, "z": 789}


def test_random_points_are_the_samples_of_rng_uniform() -> None:
    ranges = {"a": (0.0, 0.5), "b": (-3.0, 7.0), "c": (2.0, 2.0)}
    rng = np.random.default_rng(7)
    drawn = [{k: float(rng.uniform(*ranges[k])) for k in ranges} for _ in range(200)]
    points = RandomPoints(200, 7, ranges)
    assert list(points) == drawn and len(points) == 200


def test_a_partial_journal_line_is_cut_and_a_damaged_one_refused(tmp_path: Path) -> None:
    journal = tmp_path / "study.journal"
    journal.write_bytes(b'{"op_code": 0}\n{"op_code": 1}\n{"op_co')
    warnings: list[str] = []
    repair_journal(journal, warnings.append)
    assert journal.read_bytes() == b'{"op_code": 0}\n{"op_code": 1}\n'
    assert len(warnings) == 1 and "partial entry (7 bytes" in warnings[0]
    repair_journal(journal, warnings.append)  # a whole journal is left as it is
    assert len(warnings) == 1 and journal.read_bytes().endswith(b"1}\n")
    journal.write_bytes(b'{"op_code": 0}\n' + _nested(100).encode() + b"\n")
    with pytest.raises(TuneError, match=r"line 2: nested deeper.*damaged"):
        repair_journal(journal, warnings.append)
    assert not (tmp_path / "study.journal.lock").exists()  # the lock is released
