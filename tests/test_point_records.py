"""The records a study keeps of its points (every k-th tick, bounded) and ``voltarm plot``,
which overlays chosen signals of runs and study points: the thinned rows are the run's own rows,
a study point's record is that of the same run alone, and bad sources and signals are refused
in one line."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from cli_helpers import SCARA, main_of, one_line_error, results_of_a_run
from voltarm.sim import SimResult
from voltarm.studies.point_records import MAX_ROWS, stride, thinned

PNG = b"\x89PNG\r\n\x1a\n"


def _record(rows: int, n: int = 3, period: float = 0.001) -> SimResult:
    """A record of ``rows`` ticks whose every value says its tick (``k`` and ``k T``)."""
    t = np.arange(rows) * period
    k = np.arange(rows, dtype=float)[:, None]
    signals = {
        "q": np.repeat(k, n, axis=1), "X_d": np.repeat(k, 3, axis=1),
        "X": np.repeat(k, 3, axis=1) + 0.5, "e": np.repeat(k, 3, axis=1) * 1e-3,
        "v": np.repeat(k, n, axis=1), "ybar": np.zeros((rows, 3, 8)) + k[:, :, None],
    }  # fmt: skip
    meta = {"sampling_period": period, "record_every": 1, "status": "completed"}
    return SimResult(t, signals, np.zeros(3 * n), meta)


def test_a_thinned_record_keeps_every_kth_row_and_its_period(tmp_path: Path) -> None:
    full = _record(12_000)
    kept = thinned(full, 50)
    assert len(kept) == 240 and kept.meta["record_every"] == 50
    np.testing.assert_array_equal(kept["q"][:, 0], np.arange(0, 12_000, 50))
    np.testing.assert_allclose(np.diff(kept.t), kept.record_period)  # 50 ms between rows
    assert kept.record_period == pytest.approx(0.05)
    kept.save(tmp_path / "r.npz")  # a record file like a run's: loaded and checked
    back = SimResult.load(tmp_path / "r.npz")
    np.testing.assert_array_equal(back["ybar"], kept["ybar"])
    assert back.meta["record_every"] == 50


def test_a_long_record_is_thinned_to_at_most_max_rows() -> None:
    rows = 3 * MAX_ROWS * 7 + 5
    assert stride(rows, 2) == math.ceil(rows / MAX_ROWS)
    kept = thinned(_record(rows), 2)
    assert len(kept) <= MAX_ROWS
    assert stride(100, 1) == 1 and thinned(_record(100), 1) is not None


def _npz(tmp_path: Path, name: str, result: SimResult, point: dict | None = None) -> Path:
    path = tmp_path / f"{name}.npz"
    result.save(path)
    if point is not None:
        path.with_suffix(".json").write_text(json.dumps({"point": point, "status": "completed"}))
    return path


def test_plot_overlays_records_and_names_them_by_their_points(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a = _npz(tmp_path, "a", _record(300), {"variant": "paper", "sample": 3, "x": 0.1})
    b = _npz(tmp_path, "b", _record(200), {"variant": "task_pd", "sample": 3, "x": 0.1})
    out = tmp_path / "fig.png"
    rc, stdout, err = main_of(capsys, "plot", str(a), str(b.with_suffix(".json")), "--signal",
                              "e", "--signal", "ybar", "--out", str(out))  # fmt: skip
    assert rc == 0, err
    assert out.read_bytes()[:8] == PNG and "2 records" in stdout
    from voltarm.studies.plot_sources import find_records, point_label

    labels = [label for label, _ in find_records([a, b], {})]
    assert labels == ["paper, sample 3", "task_pd, sample 3"]
    assert point_label({"controller.alpha": 0.1, "controller.kd": 80.0}) == (
        "controller.alpha=0.1, controller.kd=80")  # fmt: skip


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--signal", "nope"], "--signal nope: record 'a' has no signal 'nope'; recorded:"),
        ([], "give at least one --signal"),
        (["--signal", "e", "--out", "fig.jpg.txt"], "give a file ending in .png"),
        (["--signal", "e", "--out", "missing/fig.png"], "does not exist"),
        (["--signal", "e", "--where", "variant"], "--where 'variant': expected KEY=VALUE"),
    ],
)
def test_plot_refuses_bad_signals_and_outputs_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], needle: str,
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    monkeypatch.chdir(tmp_path)
    a = _npz(tmp_path, "a", _record(50))
    rc, _, err = main_of(capsys, "plot", str(a), *args)
    one_line_error(rc, err, needle)


def test_plot_refuses_what_holds_no_record(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "p.json").write_text(json.dumps({"point": {"a": 1}}))
    rc, _, err = main_of(capsys, "plot", str(tmp_path / "p.json"), "--signal", "e",
                         "--out", str(tmp_path / "f.png"))  # fmt: skip
    one_line_error(rc, err, "kept no record")
    (tmp_path / "empty").mkdir()
    rc, _, err = main_of(capsys, "plot", str(tmp_path / "empty"), "--signal", "e",
                         "--out", str(tmp_path / "f.png"))  # fmt: skip
    one_line_error(rc, err, "holds no records")
    assert not (tmp_path / "f.png").exists()


@pytest.mark.slow
def test_a_sweep_point_keeps_its_runs_rows_and_plot_draws_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from voltarm.config import load_config
    from voltarm.experiment import Experiment

    spec: dict[str, Any] = {"name": "rec", "config": str(SCARA), "record_every": 7,
            "common": {"duration": 0.3, "outputs.figures": False, "outputs.playback": False},
            "grid": {"controller.alpha": [0.0, 0.285]}}  # fmt: skip
    path = tmp_path / "rec.yaml"
    path.write_text(yaml.safe_dump(spec))
    rc, _, err = main_of(capsys, "sweep", str(path), "--out", str(tmp_path / "o"), "--quiet",
                         "--workers", "1")  # fmt: skip
    assert rc == 0, err
    folder = tmp_path / "o" / "rec"
    for meta in sorted((folder / "points").glob("*.json")):
        point = json.loads(meta.read_text())["point"]
        kept = SimResult.load(meta.with_suffix(".npz"))
        alone = Experiment.build(load_config(SCARA, updates={**spec["common"], **point})).run()
        assert len(alone) == 300 and len(kept) == math.ceil(300 / 7)
        for name in ("q", "e", "v", "ybar"):
            np.testing.assert_array_equal(kept[name], alone[name][::7])  # the run's own rows
        np.testing.assert_array_equal(kept.t, alone.t[::7])
        assert kept.meta["record_every"] == 7
    out = tmp_path / "alpha.png"
    rc, stdout, err = main_of(capsys, "plot", str(folder), "--where", "controller.alpha=0.0",
                              "--signal", "e", "--norm", "--out", str(out))  # fmt: skip
    assert rc == 0, err
    assert "1 records" in stdout and out.read_bytes()[:8] == PNG
    run = results_of_a_run(tmp_path, capsys)  # a run folder beside a study's points
    rc, stdout, err = main_of(capsys, "plot", str(run), str(folder), "--signal", "v",
                              "--out", str(out))  # fmt: skip
    assert rc == 0 and "3 records" in stdout, err
