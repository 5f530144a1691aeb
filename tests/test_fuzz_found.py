"""What the shape fuzzer (``tests/test_fuzz_shapes.py``, ``tests/test_fuzz_damage.py``) and its
leftovers found, each kept as a plain test (issue 18, items 5, 9 and 10):

- a YAML tag given a value it cannot take (``!!timestamp "x"``, ``!!float "x"``, ``!!int "x"``,
  ``!!bool "x"``, as a value or as a key) raised PyYAML's own ``AttributeError``,
  ``ValueError`` or ``KeyError`` with a traceback: now one line naming the tag and the value;
- a URDF effort limit that sizes the default gear outside the range of a gear ratio (1e308 gave
  r ~ 1e-308 and a ``LinAlgError`` in the check) is refused naming the joint and the range;
- several runs killed in one folder are reported in one line, not one line each;
- a symbolic link that loops (``robot/robot.urdf`` of a run folder, the ``--html`` target, a
  config's ``robot.urdf``, ``motors`` or ``package_dirs``, a sweep's ``config``) raised
  Python's ``RuntimeError: Symlink loop`` from ``Path.resolve`` with a traceback: now one line;
- a sweep over a key whose values are lists (``disturbance``) or words (``controller.type``)
  wrote its table but warned ``TypeError: float() argument must be ... not 'list'`` for its
  figures: the figures take a numeric key as their axis, or are left out.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import yaml

from conftest import CONFIGS, SCARA_URDF
from voltarm.actuators import MotorBank
from voltarm.cli import main
from voltarm.errors import ConfigError, MotorParameterError
from voltarm.safe_yaml import load_yaml
from voltarm.studies.sweep import plottable

SCARA = CONFIGS / "scara_sim1.yaml"


@pytest.mark.parametrize(
    ("text", "needle"),
    [('!!timestamp "x"', "'x' is not a valid !!timestamp value"),
     ("!!timestamp 2020-13-45", "'2020-13-45' is not a valid !!timestamp value"),
     ('!!float "x"', "'x' is not a valid !!float value"),
     ('!!int "x"', "'x' is not a valid !!int value"),
     ('!!bool "x"', "'x' is not a valid !!bool value"),
     ('{!!timestamp "x": 1}', "'x' is not a valid !!timestamp value"),
     ('{a: [1, !!float "aGVsbG8="]}', "'aGVsbG8=' is not a valid !!float value")],
)  # fmt: skip
def test_a_tag_given_a_value_it_cannot_take_is_one_line(text: str, needle: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_yaml(text, "f.yaml")
    message = str(info.value)
    assert message.startswith("f.yaml: ") and needle in message and "\n" not in message


def test_a_bad_tag_through_the_command_line_is_one_line(capfd: pytest.CaptureFixture[str]) -> None:
    rc = main(["check", str(SCARA), "--set", 'controller.kp=!!timestamp "x"'])
    _, err = capfd.readouterr()
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert "is not a valid !!timestamp value" in err


@pytest.mark.parametrize("effort", [1e308, 1e-300, 1e12])
def test_an_effort_limit_that_sizes_no_gear_is_refused_naming_the_joint(effort: float) -> None:
    with pytest.raises(MotorParameterError, match=r"joint 'b' has an effort limit of") as info:
        MotorBank.for_effort_limits(["a", "b"], [50.0, effort])
    assert "gear" in str(info.value) and "motor table" in str(info.value)
    assert MotorBank.for_effort_limits(["a", "b"], [50.0, 6.0e9]).r[1] > 0


def test_an_effort_limit_of_1e308_in_a_urdf_is_one_line(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    urdf = tmp_path / "strong.urdf"
    urdf.write_text(SCARA_URDF.read_text().replace('effort="650"', 'effort="1e308"', 1))
    common = ["--set", f"robot.urdf={urdf}", "--set", "motors=null", "--set", "duration=0.05"]
    for args in (["check", str(SCARA), *common],
                 ["run", str(SCARA), *common, "--out", str(tmp_path / "out"), "--no-figures",
                  "--no-playback", "--quiet"]):  # fmt: skip
        rc = main(args)
        _, err = capfd.readouterr()
        lines = [line for line in err.splitlines() if line.strip()]
        assert rc == 2 and len(lines) == 1, err
        assert "joint 'joint1' has an effort limit of 1e+308" in lines[0], lines
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_many_killed_runs_are_noted_in_one_line(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    from fuzz_apply import make_partial

    config = yaml.safe_load(SCARA.read_text())
    config.update(
        duration=0.05,
        outputs={"figures": False, "playback": False},
        monitor={"stability_check": "off"},
    )
    config["robot"]["urdf"] = str(SCARA_URDF)
    config["motors"] = str(SCARA.parent.parent / "robots" / "scara" / "motors.yaml")
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(config))
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "exp.yaml"), "--out", str(tmp_path / "t"), "--quiet"]) == 0
    (template,) = (tmp_path / "t").iterdir()
    out.mkdir()
    good = {"kind": "folder", "owner": "dead", "progress": "good", "info": "good",
            "meta": "good", "arrays": "good", "record": "none"}  # fmt: skip
    for i in range(5):
        make_partial(out, template, good, f"killed{i}")
    capfd.readouterr()
    assert main(["run", str(tmp_path / "exp.yaml"), "--out", str(out), "--quiet"]) == 0
    _, err = capfd.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "the records of 5 runs that were killed are kept in" in lines[0]
    assert len([p for p in out.iterdir() if "-incomplete" in p.name]) == 5
    shutil.rmtree(tmp_path / "t")


def test_sweep_figures_take_a_numeric_key_as_their_axis() -> None:
    rows = [{"disturbance": [], "controller.kp": 1.0, "controller.type": "task_pd"},
            {"disturbance": [{"type": "noise"}], "controller.kp": 2.0,
             "controller.type": "fuzzy_task_space"}]  # fmt: skip
    plot = plottable(rows, ["disturbance", "controller.type", "controller.kp"])
    assert plot is not None
    plotted, keys = plot
    assert keys == ["controller.kp", "disturbance", "controller.type"]
    assert plotted[1]["disturbance"] == "[{'type': 'noise'}]" and plotted[0]["controller.kp"] == 1
    assert plottable(rows, ["disturbance", "controller.type"]) is None
    assert plottable([{"a": True}, {"a": 2.0}], ["a"]) is None  # a boolean is no number


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs")
    args = ["--set", "duration=0.05", "--set", "monitor.stability_check=off"]
    assert main(["run", str(SCARA), "--out", str(out), "--quiet", "--no-figures",
                 "--no-playback", *args]) == 0  # fmt: skip
    (folder,) = out.iterdir()
    return folder


def _one_line(capfd: pytest.CaptureFixture[str], args: list[str], needle: str) -> None:
    rc = main(args)
    _, err = capfd.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert needle in lines[0], lines


def test_symbolic_links_that_loop_are_one_line(
    tmp_path: Path, run_folder: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    loops = "is a symbolic link that loops"
    folder = tmp_path / "shared"
    shutil.copytree(run_folder, folder)
    (folder / "robot" / "robot.urdf").unlink()
    (folder / "robot" / "robot.urdf").symlink_to(folder / "robot" / "robot.urdf")
    page = tmp_path / "page.html"
    page.symlink_to(page)
    _one_line(
        capfd, ["export", str(run_folder), "--html", str(page)], f"--html {str(page)!r} {loops}"
    )
    loop = tmp_path / "loop.yaml"
    loop.symlink_to(loop)
    relative = os.path.relpath(loop, SCARA.parent)  # a path relative to the config is resolved
    for key in ("robot.urdf", "motors", "robot.package_dirs"):
        value = f"[{relative}]" if key == "robot.package_dirs" else relative
        _one_line(capfd, ["check", str(SCARA), "--set", f"{key}={value}"], loops)
    spec = tmp_path / "sweep.yaml"
    spec.write_text(yaml.safe_dump({"name": "s", "config": str(loop),
                                    "grid": {"controller.kp": [1.0]}}))  # fmt: skip
    _one_line(capfd, ["sweep", str(spec), "--out", str(tmp_path / "o"), "--limit", "0"], loops)
    # a run folder whose robot.urdf loops: its config's URDF is used, as when it is missing
    rc = main(["export", str(folder), "--html", str(tmp_path / "p.html")])
    _, err = capfd.readouterr()
    assert rc == 0 and "Traceback" not in err and (tmp_path / "p.html").is_file(), err


# --- the shapes earlier reports named, through the fuzzer's harness, in every run -------------

REPORTED = ["compare_deep_spec", "timestamp_tag", "float_tag_scenarios", "timestamp_tag_motors",
            "export_record_every_0", "deep_cache_entry", "urdf_loop_export", "urdf_loop_play",
            "killed_runs", "effort_1e308", "html_loop"]  # fmt: skip


def _reported_args(ws: dict, case: str) -> list[str]:
    """Make the shape of ``case`` in the fuzzer's work folder; return the command."""
    from fuzz_apply import damage_folder, make_partial, plant_cache

    root, inp, out = ws["root"], ws["root"] / "in", str(ws["root"] / "out")
    folder = root / "out" / "damaged"
    if case in ("export_record_every_0", "urdf_loop_export", "urdf_loop_play", "html_loop"):
        shutil.copytree(ws["template"], folder, symlinks=True)
    if case == "compare_deep_spec":
        (inp / "compare.yaml").write_text("name: cmp\nscenarios: " + "{a: " * 3000 + "1"
                                          + "}" * 3000 + "\n")  # fmt: skip
        return ["compare", "in/compare.yaml", "--out", out]
    if case == "timestamp_tag":
        return ["run", "in/exp.yaml", "--out", out, "--set", 'controller.kp=!!timestamp "x"']
    if case == "float_tag_scenarios":
        (inp / "scenarios.yaml").write_text('{"heavy": {"uncertainty.payload_mass": 1.0}, '
                                            '"motors": !!float "aGVsbG8="}')  # fmt: skip
        return ["tune", "in/exp.yaml", "--trials", "1", "--out", out, "--quiet", "--scheduler",
                ws["scheduler"], "--scenario", "in/scenarios.yaml"]  # fmt: skip
    if case == "timestamp_tag_motors":
        (inp / "motors.yaml").write_text('{"R": 1.6, "x": !!timestamp "aGVsbG8="}')
        config = yaml.safe_load((inp / "exp.yaml").read_text())
        config["motors"] = "motors.yaml"
        (inp / "exp.yaml").write_text(yaml.safe_dump(config))
        return ["run", "in/exp.yaml", "--out", out, "--quiet"]
    if case == "export_record_every_0":
        damage_folder(folder, [("results", "results.npz", ("meta:merge", (
            "record_every_0", '{"sampling_period": 0.001, "record_every": 0}')))])  # fmt: skip
        return ["export", str(folder), "--html", str(root / "out" / "p.html")]
    if case == "deep_cache_entry":
        plant_cache(root / "cache", "folder", "deep", b"[" * 100_000 + b"]" * 100_000,
                    SCARA_URDF.read_text(), ws["entry"])  # fmt: skip
        return ["run", "in/exp.yaml", "--out", out, "--quiet"]
    if case in ("urdf_loop_export", "urdf_loop_play", "html_loop"):
        damage_folder(folder, [("link", "robot/robot.urdf", "self")] * (case != "html_loop"))
        if case == "html_loop":
            (root / "out" / "p.html").symlink_to(root / "out" / "p.html")
        if case == "urdf_loop_play":
            return ["play", str(folder), "--loops", "1", "--speed", "50", "--fps", "2"]
        return ["export", str(folder), "--html", str(root / "out" / "p.html")]
    if case == "killed_runs":
        good = {"kind": "folder", "owner": "dead", "progress": "good", "info": "good",
                "meta": "good", "arrays": "good", "record": "none"}  # fmt: skip
        for i in range(6):
            make_partial(root / "out", ws["template"], good, f"killed{i}")
        return ["run", "in/exp.yaml", "--out", out, "--quiet"]
    (inp / "strong.urdf").write_text(
        SCARA_URDF.read_text().replace('effort="650"', 'effort="1e308"', 1)
    )
    return ["check", "in/exp.yaml", "--set", "robot.urdf=strong.urdf", "--set", "motors=null"]


@pytest.mark.slow
@pytest.mark.parametrize("case", REPORTED)
def test_reported_shapes_keep_the_contract(case: str, fuzz_ws: dict) -> None:
    from fuzz_harness import check, reset, run_case

    reset(fuzz_ws)
    args = _reported_args(fuzz_ws, case)
    outcome = run_case(args, fuzz_ws["root"])
    check(fuzz_ws, "reported", args[0], [f"reported:{case}"], {"args": args}, outcome)
    succeeds = ("urdf_loop_export", "urdf_loop_play", "killed_runs", "deep_cache_entry")
    assert outcome.rc == (0 if case in succeeds else 2), outcome.err
