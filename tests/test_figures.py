"""A run's figures for a paper: each format a valid file of its kind, errors in mm on a linear
axis unless asked (read back from the matplotlib axes), titles without the run's name unless
asked, ``voltarm figures`` redrawing the same set from a run folder; a study's LaTeX and CSV
tables beside the markdown."""

from __future__ import annotations

import csv
import io
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from conftest import CONFIGS
from voltarm.analysis import figures
from voltarm.analysis.figures import FigureStyle
from voltarm.analysis.metrics import error_norm
from voltarm.cli import main
from voltarm.config import load_config
from voltarm.errors import ConfigError
from voltarm.experiment import Experiment
from voltarm.sim import SimResult
from voltarm.studies.table import latex_table, markdown_table, write_tables

SIM1 = CONFIGS / "scara_sim1.yaml"
#: Every figure of a run of the paper's controller on the SCARA.
ALL = {"voltages", "currents", "joints", "path_xy", "z", "tracking_error", "task_error",
       "consequents", "estimator"}  # fmt: skip


@pytest.fixture(scope="module")
def sim1() -> SimResult:
    return Experiment.build(load_config(SIM1, ["duration=0.3"])).run()


def _valid(path: Path) -> None:
    data = path.read_bytes()
    if path.suffix == ".png":
        assert data.startswith(b"\x89PNG\r\n\x1a\n"), path
    elif path.suffix == ".pdf":
        assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF"), path
        assert b"/Type3" not in data  # TrueType text, as a paper's submission system wants
    else:
        root = ET.fromstring(data)
        assert root.tag in ("svg", "{http://www.w3.org/2000/svg}svg"), root.tag


def test_each_format_is_a_valid_file_of_its_kind(sim1: SimResult, tmp_path: Path) -> None:
    written = figures.save(figures.estimator(sim1, FigureStyle()), tmp_path / "estimator",
                           figures.FORMATS)  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "estimator.pdf", "estimator.png", "estimator.svg"]  # fmt: skip
    for path in written:
        _valid(path)
    assert set(figures.figure_names(sim1)) == ALL  # (all of them: the slow test below)
    with pytest.raises(ValueError, match="each one of"):
        FigureStyle(formats=("jpg",))


def _axes(fig: Any) -> list[Any]:
    return list(fig.axes)


def test_the_error_axes_are_in_mm_and_linear_by_default(sim1: SimResult) -> None:
    truth_mm = 1e3 * np.linalg.norm(sim1["X_d"] - sim1["X"], axis=1)  # position task, xyz
    (ax,) = _axes(figures.tracking_error(sim1, FigureStyle()))
    assert ax.get_yscale() == "linear" and "[mm]" in ax.get_ylabel()
    np.testing.assert_allclose(ax.lines[0].get_ydata(), truth_mm, rtol=1e-9, atol=1e-12)
    assert ax.get_ylim()[1] < 1.5 * truth_mm.max()  # the axis is the data's, in mm
    panels = _axes(figures.task_error(sim1, FigureStyle()))
    assert [a.get_ylabel() for a in panels] == ["e_x [mm]", "e_y [mm]", "e_z [mm]"]
    for i, a in enumerate(panels):
        assert a.get_yscale() == "linear"
        np.testing.assert_allclose(a.lines[0].get_ydata(), 1e3 * (sim1["X_d"] - sim1["X"])[:, i],
                                   rtol=1e-9, atol=1e-12)  # fmt: skip
    (ax,) = _axes(figures.tracking_error(sim1, FigureStyle(error_axis="log")))
    assert ax.get_yscale() == "log"
    drawn = np.asarray(ax.lines[0].get_ydata())
    assert np.nanmin(drawn) == pytest.approx(truth_mm[truth_mm > 0].min(), rel=1e-9)  # no floor
    assert np.array_equal(np.isnan(drawn), error_norm(sim1) == 0)  # a zero error left out
    late = truth_mm[sim1.t >= 0.1].min()  # the axis starts a decade below the settled error
    assert late / 10 <= ax.get_ylim()[0] <= late


def test_z_is_in_mm_without_an_offset(sim1: SimResult) -> None:
    fig = figures.z_over_time(sim1, FigureStyle())
    FigureCanvasAgg(fig).draw()
    (ax,) = _axes(fig)
    assert ax.get_ylabel() == "z [mm]"
    np.testing.assert_allclose(ax.lines[1].get_ydata(), 1e3 * sim1["X"][:, 2])
    assert ax.yaxis.get_major_formatter().get_offset() == ""
    labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert labels and all(re.fullmatch(r"[−-]?\d+(\.\d{1,3})?", s) for s in labels), labels


def _titles(fig: object) -> list[str]:
    texts = [a.get_title() for a in _axes(fig)]
    return [t for t in [*texts, fig.get_suptitle()] if t]  # type: ignore[attr-defined]


def test_titles_name_the_run_only_when_asked(sim1: SimResult) -> None:
    name = sim1.meta["experiment"]
    for draw in (figures.voltages, figures.tracking_error, figures.estimator):
        assert _titles(draw(sim1, FigureStyle())) and not any(
            name in t for t in _titles(draw(sim1, FigureStyle())))  # fmt: skip
        assert any(name in t for t in _titles(draw(sim1, FigureStyle(titles="run"))))
        assert _titles(draw(sim1, FigureStyle(titles="none"))) == []


def test_the_estimator_figure_draws_f_and_psi(sim1: SimResult) -> None:
    panels = _axes(figures.estimator(sim1, FigureStyle()))
    assert len(panels) == 3
    for i, ax in enumerate(panels):
        labels = [line.get_label() for line in ax.lines]
        assert labels[0].startswith(f"psi{i + 1}") and labels[1] == f"f{i + 1} (estimator)"
        np.testing.assert_array_equal(ax.lines[0].get_ydata(), sim1["psi"][:, i])
        np.testing.assert_array_equal(ax.lines[1].get_ydata(), sim1["f"][:, i])
        late = sim1["psi"][sim1.t >= 0.1, i]  # the axis holds psi from the settle time on
        lo, hi = ax.get_ylim()
        assert lo <= late.min() and late.max() <= hi


def _run_folder(tmp_path: Path, *extra: str) -> Path:
    out = tmp_path / "runs"
    assert main(["run", str(SIM1), "--out", str(out), "--quiet", "--no-playback", "--set",
                 "duration=0.2", *extra]) == 0  # fmt: skip
    (folder,) = [p for p in out.iterdir() if not p.name.startswith(".")]
    return folder


@pytest.mark.slow
def test_voltarm_figures_redraws_the_same_set_from_a_run_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _run_folder(tmp_path, "--set", "outputs.figure_format=[png, svg]")
    figs = folder / "figures"
    first = {p.name: p.read_bytes() for p in figs.iterdir()}
    assert set(first) == {f"{n}.{f}" for n in ALL for f in ("png", "svg")}
    for path in figs.iterdir():
        _valid(path)
    assert main(["figures", str(folder)]) == 0  # the run's own formats, from its config.yaml
    assert "wrote 9 figures (png, svg)" in capsys.readouterr().out
    again = {p.name: p.read_bytes() for p in figs.iterdir()}
    assert again == first  # the same files, to the byte
    assert main(["figures", str(folder), "--format", "pdf", "--error-axis", "log"]) == 0
    pdfs = sorted(figs.iterdir())
    assert {p.name for p in pdfs} == {f"{n}.pdf" for n in ALL}
    for path in pdfs:
        _valid(path)


def test_the_figure_keys_are_checked() -> None:
    loaded = load_config(SIM1, ["outputs.figure_format=[pdf, svg]", "outputs.error_axis=log"])
    assert loaded.config.outputs.figure_formats() == ("pdf", "svg")
    for bad, words in (("outputs.figure_format=jpg", "figure_format"),
                       ("outputs.figure_format=[pdf, pdf]", "listed twice"),
                       ("outputs.error_axis=semilog", "error_axis"),
                       ("outputs.figure_titles=yes", "figure_titles")):  # fmt: skip
        with pytest.raises(ConfigError, match=words):
            load_config(SIM1, [bad])


# --- the tables of a study -------------------------------------------------------------------

ROWS: list[dict[str, Any]] = [
    {"scenario": "sim_1", "variant": "fuzzy_task_space", "tracking_rms_m": 2.5e-4,
     "tracking_rms_last_half_m": 1.62e-4, "tracking_max_last_half_m": 1.97e-4,
     "voltage_max_abs_v": 26.4, "saturation_fraction": 0.0, "energy_j": 12.5, "steps": 12000,
     "ticks_planned": 12000, "wall_time_s": 0.7, "status": "completed"},
    {"scenario": "sim_1", "variant": "task_pd", "tracking_rms_m": 3.1e-2,
     "tracking_rms_last_half_m": 2.9e-2, "tracking_max_last_half_m": 4.0e-2,
     "voltage_max_abs_v": 40.0, "saturation_fraction": 0.35, "energy_j": 1e5, "steps": 6000,
     "ticks_planned": 12000, "wall_time_s": 0.3, "status": "diverged",
     "reason": "saturated 35 % of the ticks"},
]  # fmt: skip
KEYS = ("scenario", "variant")


def test_the_latex_table_has_one_escaped_row_per_run() -> None:
    tex = latex_table(ROWS, KEYS)
    lines = tex.splitlines()
    assert lines[0].startswith("\\begin{tabular}{") and "\\end{tabular}" in lines
    assert lines.index("\\toprule") < lines.index("\\midrule") < lines.index("\\bottomrule")
    body = lines[lines.index("\\midrule") + 1 : lines.index("\\bottomrule")]
    assert len(body) == len(ROWS) and all(row.endswith("\\\\") for row in body)
    columns = len(lines[0].split("{")[2].rstrip("}"))
    header = lines[lines.index("\\toprule") + 1]
    for row in [header, *body]:  # as many cells as the column spec says
        assert len(re.split(r"(?<!\\)&", row)) == columns, row
    assert not re.search(r"(?<!\\)_", tex.replace("\\_", "")), "an unescaped underscore"
    assert not re.search(r"(?<!\\)%", "\n".join(lines[:-1])), "an unescaped percent sign"
    assert tex.count("{") == tex.count("}")
    assert "fuzzy\\_task\\_space" in body[0] and "task\\_pd" in body[1]
    assert "0.162" in body[0]  # metres in the record, millimetres in the paper's table
    assert "\\textbf{diverged}" in body[1] and "(29)" in body[1]  # marked, metrics bracketed
    assert lines[-1].startswith("% 2 runs: 1 completed, 1 diverged")


def _markdown_rows(text: str) -> list[list[str]]:
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in lines[2:]]


def test_the_csv_and_the_markdown_hold_the_same_rows(tmp_path: Path) -> None:
    write_tables(tmp_path, ROWS, KEYS)
    assert {p.name for p in tmp_path.iterdir()} == {"table.md", "table.csv", "table.tex"}
    md = _markdown_rows((tmp_path / "table.md").read_text())
    assert (tmp_path / "table.md").read_text() == markdown_table(ROWS, KEYS)
    text = (tmp_path / "table.csv").read_text()
    data = [ln for ln in text.splitlines() if not ln.startswith("#")]  # the counts' comment
    parsed = list(csv.DictReader(io.StringIO("\n".join(data))))
    assert len(parsed) == len(md) == len(ROWS)
    for row, cells, source in zip(parsed, md, ROWS, strict=True):
        assert [row[k] for k in KEYS] == cells[: len(KEYS)]
        assert row["status"] == source["status"] and str(source["status"]) in cells[-2]
        for j, metric in enumerate(("tracking_rms_m", "tracking_rms_last_half_m")):
            shown = float(cells[len(KEYS) + j].strip("()"))
            assert float(row[metric]) == pytest.approx(shown, rel=1e-3)
