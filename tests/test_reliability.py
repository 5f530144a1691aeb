"""Issue 13: nothing lost, nothing outside --out, no traceback; and issue 11's whole run folders.

Each test names the defect of issue 13 it covers (d1 .. d9). Most call ``voltarm.cli.main``
in-process (fast); the signal tests run the command in a child process.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import CONFIGS, ROOT, SCARA_MOTORS, SCARA_URDF
from voltarm.cli import main
from voltarm.config import load_config
from voltarm.errors import MalformedURDFError, RunInterruptedError
from voltarm.experiment import RECORD_BUDGET_BYTES, Experiment
from voltarm.runs import clean_stale_partials, load_run
from voltarm.sim import simulate

SCARA = CONFIGS / "scara_sim1.yaml"
FAST = ["--quiet", "--no-figures", "--no-playback", "--set", "duration=0.05"]


def _main(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    try:
        rc = main(list(args))
    except SystemExit as exc:  # argparse refusals
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return rc, out, err


def _one_line_error(rc: int, err: str, needle: str = "") -> None:
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert 1 <= len(lines) <= 3, err
    assert needle in err, err


def _scara_copy(tmp_path: Path, mutate: dict | None = None) -> Path:
    raw = yaml.safe_load(SCARA.read_text())
    raw["robot"]["urdf"] = str(SCARA_URDF)
    raw["motors"] = str(SCARA_MOTORS)
    raw.update(mutate or {})
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _urdf_with(tmp_path: Path, old: str, new: str, name: str = "arm.urdf") -> Path:
    text = SCARA_URDF.read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


# --- d1: a finished simulation is never thrown away -------------------------------------------


def test_d1_missing_mesh_refused_before_the_run(tmp_path: Path, capsys) -> None:
    urdf = _urdf_with(tmp_path, "<visual>", '<visual><geometry><mesh filename="gone.stl"/>'
                      "</geometry></visual><visual>")  # fmt: skip
    rc, out, err = _main(capsys, "run", str(SCARA), "--out", str(tmp_path / "o"), "--quiet",
                         "--set", f"robot.urdf={urdf}", "--set", "duration=0.05")  # fmt: skip
    _one_line_error(rc, err, "gone.stl")
    assert "ticks" not in out  # refused before the simulation
    assert not any((tmp_path / "o").iterdir())


def test_d1_failed_product_is_recorded_and_the_run_kept(tmp_path: Path, capsys, monkeypatch):
    import voltarm.viz

    def broken(*args: object, **kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(voltarm.viz, "export_html", broken)
    rc, _out, err = _main(capsys, "run", str(SCARA), "--out", str(tmp_path), "--quiet",
                         "--no-figures", "--set", "duration=0.05")  # fmt: skip
    assert rc == 0, err
    (folder,) = tmp_path.iterdir()
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["products"]["playback.html"].startswith("failed: OSError")
    assert "playback.html not written" in err and "Traceback" not in err
    assert (folder / "results.npz").is_file() and (folder / "config.yaml").is_file()
    assert not (folder / "playback.html").exists()
    assert len(load_run(folder)[0]) == 50


def test_d1_out_that_is_a_file_refused_before_the_run(tmp_path: Path, capsys) -> None:
    (tmp_path / "afile").write_text("x")
    rc, out, err = _main(capsys, "run", str(SCARA), "--out", str(tmp_path / "afile"), *FAST)
    _one_line_error(rc, err, "is a file, not a folder")
    assert "ticks" not in out


def test_d1_compare_validates_every_variant_before_running(tmp_path: Path, capsys) -> None:
    spec = {
        "name": "cmp",
        "scenarios": {"s1": {"config": str(SCARA), "set": {"duration": 0.05}}},
        "variants": {"paper": {}, "bad": {"controller.kd": -1.0}},
    }
    path = tmp_path / "cmp.yaml"
    path.write_text(yaml.safe_dump(spec))
    rc, out, err = _main(capsys, "compare", str(path), "--out", str(tmp_path / "o"))
    _one_line_error(rc, err, "s1 / bad")
    assert "compare: s1 / paper" not in out  # no run was started, none is lost


# --- d2: names are names -------------------------------------------------------------------


@pytest.mark.parametrize("name", ["/../../../tmp/elsewhere", "../x", "a/b", "..", ".hidden"])
def test_d2_run_name_cannot_leave_out(tmp_path: Path, capsys, name: str) -> None:
    rc, _, err = _main(capsys, "run", str(SCARA), "--out", str(tmp_path / "o"), *FAST,
                       "--set", f"name={name}")  # fmt: skip
    _one_line_error(rc, err, "cannot be a folder name: a name is letters")
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    assert not Path("/tmp/elsewhere").exists()


@pytest.mark.parametrize("kind", ["compare", "sweep"])
def test_d2_study_names_cannot_leave_out(tmp_path: Path, capsys, kind: str) -> None:
    for name in ("../../x", str(tmp_path / "abs")):
        if kind == "compare":
            spec = {"name": name, "scenarios": {"s": {"config": str(SCARA)}},
                    "variants": {"v": {}}}  # fmt: skip
        else:
            spec = {"name": name, "config": str(SCARA), "grid": {"controller.alpha": [0.0]}}
        path = tmp_path / "spec.yaml"
        path.write_text(yaml.safe_dump(spec))
        rc, _, err = _main(capsys, kind, str(path), "--out", str(tmp_path / "o"))
        _one_line_error(rc, err, "cannot be a folder name")
    assert not (tmp_path / "abs").exists() and not (tmp_path.parent / "x").exists()


def test_d2_tune_name_cannot_leave_out(tmp_path: Path, capsys) -> None:
    rc, _, err = _main(capsys, "tune", str(SCARA), "--trials", "1", "--out", str(tmp_path),
                       "--name", "../escape")  # fmt: skip
    _one_line_error(rc, err, "cannot be a folder name")
    assert not (tmp_path.parent / "escape").exists()


# --- d3: sweep resume --------------------------------------------------------------------------


def _sweep_spec(tmp_path: Path, common: dict, grid: dict | None = None) -> Path:
    spec = {"name": "sw", "config": str(SCARA), "common": common,
            "grid": grid or {"controller.alpha": [0.0, 0.285]}}  # fmt: skip
    path = tmp_path / "sw.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_d3_sweep_resume_refuses_a_changed_experiment(tmp_path: Path, capsys) -> None:
    from voltarm.study import point_id, sweep, sweep_identity

    path = _sweep_spec(tmp_path, {"duration": 0.1})
    sweep(path, tmp_path / "out", workers=1, progress=False)
    spec_before = (tmp_path / "out" / "sw" / "spec.yaml").read_bytes()
    path = _sweep_spec(tmp_path, {"duration": 0.05})
    rc, _, err = _main(capsys, "sweep", str(path), "--out", str(tmp_path / "out"), "--quiet")
    _one_line_error(rc, err, "holds a sweep of another experiment")
    assert (tmp_path / "out" / "sw" / "spec.yaml").read_bytes() == spec_before
    table = (tmp_path / "out" / "sw" / "table.csv").read_text()
    assert ",100," in table and ",50," not in table  # no mix of old and new points
    # the id covers the common part and the config's content
    from voltarm.study import SweepSpec

    a = SweepSpec(name="a", config=SCARA, common={"duration": 1.0})
    b = SweepSpec(name="a", config=SCARA, common={"duration": 2.0})
    p = {"controller.alpha": 0.0}
    assert point_id(p, sweep_identity(a, SCARA)) != point_id(p, sweep_identity(b, SCARA))


def test_d3_retry_failed_and_corrupt_points(tmp_path: Path, capsys) -> None:
    from voltarm.study import sweep

    path = _sweep_spec(tmp_path, {"duration": 0.05},
                       {"controller.alpha": [0.0], "controller.kd": [108.0, -1.0]})  # fmt: skip
    study = sweep(path, tmp_path / "out", workers=1, progress=False)
    points = tmp_path / "out" / "sw" / "points"
    failed = [f for f in points.glob("*.json") if json.loads(f.read_text())["status"] == "failed"]
    good = [f for f in points.glob("*.json") if f not in failed]
    assert len(study.rows) == 2 and len(failed) == 1
    stamp = json.loads(failed[0].read_text())["started"]
    good[0].write_text('{"status": "compl')  # corrupt
    warnings: list[str] = []
    study = sweep(path, tmp_path / "out", workers=1, progress=False, retry_failed=True,
                  warn=warnings.append)  # fmt: skip
    assert any(good[0].name in w and "corrupt" in w for w in warnings), warnings
    assert json.loads(good[0].read_text())["status"] == "completed"  # rerun
    assert json.loads(failed[0].read_text())["started"] != stamp  # retried
    assert len(study.rows) == 2


# --- d4: one line and exit 2, never a traceback -----------------------------------------------


def _results_of_a_run(tmp_path: Path, capsys) -> Path:
    rc, _, err = _main(capsys, "run", str(SCARA), "--out", str(tmp_path / "runs"), *FAST)
    assert rc == 0, err
    (folder,) = (tmp_path / "runs").iterdir()
    return folder


def test_d4_binary_files(tmp_path: Path, capsys) -> None:
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(bytes(range(256)) * 4)
    rc, _, err = _main(capsys, "run", str(binary), *FAST)
    _one_line_error(rc, err, "not UTF-8 text")
    rc, _, err = _main(capsys, "run", str(SCARA), *FAST, "--out", str(tmp_path),
                       "--set", f"motors={binary}")  # fmt: skip
    _one_line_error(rc, err, "not UTF-8 text")
    rc, _, err = _main(capsys, "sweep", str(binary), "--out", str(tmp_path))
    _one_line_error(rc, err, "not UTF-8 text")


@pytest.mark.parametrize(
    "assignment, needle",
    [
        ("controller.alpha=.inf", "finite"),
        ("controller.membership={e: {center: 0.1, width: .inf}, ed: 0.5, edd: 5.0}", "finite"),
        ("sampling_period=1e-9", "ticks"),
        ("sampling_period=1e-320", "out of range"),  # below the magnitudes computed with
        ("monitor.path_samples=1000000000", "path_samples"),
        ("integration.substeps=1000000000", "substeps"),
    ],
)
def test_d4_values_that_raised(tmp_path: Path, capsys, assignment: str, needle: str) -> None:
    rc, _, err = _main(capsys, "run", str(SCARA), "--out", str(tmp_path), "--quiet",
                       "--no-figures", "--no-playback", "--set", assignment)  # fmt: skip
    _one_line_error(rc, err, needle)


@pytest.mark.parametrize("damage", ["truncated", "empty", "not_a_zip", "no_meta"])
@pytest.mark.parametrize("command", ["play", "export"])
def test_d4_damaged_results(tmp_path: Path, capsys, damage: str, command: str) -> None:
    folder = _results_of_a_run(tmp_path, capsys)
    npz = folder / "results.npz"
    data = npz.read_bytes()
    if damage == "truncated":
        npz.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        npz.write_bytes(b"")
    elif damage == "not_a_zip":
        npz.write_bytes(b"hello" * 100)
    else:
        np.savez(npz, t=np.zeros(3))
    extra = ["--html", str(tmp_path / "p.html")] if command == "export" else ["--loops", "1"]
    rc, _, err = _main(capsys, command, str(folder), *extra)
    _one_line_error(rc, err, "results")


def test_d4_scheduler_garbage_and_unreachable(tmp_path: Path, capsys) -> None:
    path = _sweep_spec(tmp_path, {"duration": 0.05})
    for address in ("garbage", "tcp://127.0.0.1:9"):
        start = time.monotonic()
        rc, _, err = _main(capsys, "sweep", str(path), "--out", str(tmp_path / "o"),
                           "--scheduler", address, "--quiet")  # fmt: skip
        _one_line_error(rc, err, "cannot reach a Dask scheduler")
        assert time.monotonic() - start < 20


@pytest.mark.parametrize(
    "kind, spec, needle",
    [
        ("sweep", {"grid": {"controller.alpha": []}}, "no values"),
        ("sweep", {"grid": {}}, "grid or a random sample"),
        ("sweep", {"random": {"samples": 2, "ranges": {"controller.alpha": [0.5, 0.0]}}},
         "reversed"),
        ("sweep", {"grid": {"controller.alpha": [0.1, 0.1]}}, "more than once"),
        ("compare", {"variants": {}}, "at least one variant"),
    ],
)  # fmt: skip
def test_d4_bad_study_specs(tmp_path: Path, capsys, kind: str, spec: dict, needle: str) -> None:
    base = {"name": "s", "config": str(SCARA)} if kind == "sweep" else {
        "name": "s", "scenarios": {"a": {"config": str(SCARA)}}}  # fmt: skip
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({**base, **spec}))
    rc, _, err = _main(capsys, kind, str(path), "--out", str(tmp_path / "o"), *(
        ["--quiet"] if kind == "sweep" else []))  # fmt: skip
    _one_line_error(rc, err, needle)


def test_d4_sweep_out_that_is_a_file(tmp_path: Path, capsys) -> None:
    path = _sweep_spec(tmp_path, {"duration": 0.05})
    (tmp_path / "f").write_text("")
    rc, _, err = _main(capsys, "sweep", str(path), "--out", str(tmp_path / "f"), "--quiet")
    _one_line_error(rc, err, "is a file")


def test_d4_export_targets_and_fps(tmp_path: Path, capsys) -> None:
    folder = _results_of_a_run(tmp_path, capsys)
    rc, _, err = _main(capsys, "export", str(folder), "--html", str(tmp_path))
    _one_line_error(rc, err, "is a folder")
    rc, _, err = _main(capsys, "export", str(folder), "--html", str(tmp_path / "no" / "p.html"))
    _one_line_error(rc, err, "does not exist")
    rc, _, err = _main(capsys, "export", str(folder), "--html", str(tmp_path / "p.html"),
                       "--fps", "inf")  # fmt: skip
    assert rc == 2 and "finite number > 0" in err and "Traceback" not in err


# --- d5: validation gaps -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "assignment",
    [
        "controller.kp=.inf", "controller.kd=.inf", "controller.jacobian_scale=.inf",
        "controller.initial_consequents=.inf", "controller.voltage_scale=.inf",
        "controller.voltage_scale=[[1, 0, 0], [0, .inf, 0], [0, 0, 1]]",
        "controller.null_space={gain: 1.0, damping: .inf}", "controller.kp=.nan",
        "disturbance=[{type: sine, amplitude: .inf, frequency: 1.0}]",
        "disturbance=[{type: sine, amplitude: 1.0, frequency: .inf}]",
        "uncertainty.payload_mass=.inf", "uncertainty.sensor.noise_q=.inf",
        "trajectory.period=.inf", "sampling_period=true", "duration=true",
        "controller.alpha=false",
    ],
)  # fmt: skip
def test_d5_non_finite_and_boolean_numbers_refused(assignment: str) -> None:
    from voltarm.errors import ConfigError

    with pytest.raises(ConfigError, match=r"finite|a boolean"):
        load_config(SCARA, [assignment])


def test_d5_new_controller_options_still_work() -> None:
    for sets in (["controller.gains=auto"], ["controller.voltage_scale=model"],
                 ["controller.voltage_scale=[1.0, 2.0, 3.0]"],
                 ["controller.null_space={gain: 2.0, damping: 1.0}"]):  # fmt: skip
        load_config(SCARA, sets)


@pytest.mark.parametrize(
    "old, new, needle",
    [
        ('<mass value="10.0"/>', '<mass value="-1.0"/>', "mass -1 kg"),
        ('ixx="0.0"', 'ixx="-1.0"', "not positive semi-definite"),
    ],
)
def test_d5_impossible_inertials_refused_with_the_link(tmp_path: Path, old, new, needle) -> None:
    from voltarm.robot import Robot

    text = SCARA_URDF.read_text()
    if old not in text:
        pytest.skip(f"{old} not in the SCARA description")
    urdf = _urdf_with(tmp_path, old, new)
    with pytest.raises(MalformedURDFError, match=needle) as info:
        Robot.from_urdf(urdf, "tool0", {"joint4": 0.0})
    assert "link 'link" in str(info.value)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["sweep", "S", "--workers", "0"], "at least 1"),
        (["sweep", "S", "--workers", "-1"], "at least 1"),
        (["sweep", "S", "--limit", "-1"], "at least 0"),
        (["play", "R", "--loops", "-1"], "at least 0"),
        (["run", "C", "--live-fps", "0"], "> 0"),
    ],
)
def test_d5_counts_refused(capsys, args: list[str], needle: str) -> None:
    rc, _, err = _main(capsys, *args)
    assert rc == 2 and needle in err and "Traceback" not in err


# --- d6: debris and orphans --------------------------------------------------------------------


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT / "src")}


def test_d6_sigterm_keeps_the_finished_ticks(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "voltarm.cli", "run", str(SCARA), "--out", str(tmp_path),
         "--no-figures", "--no-playback", "--set", "duration=600",
         "--set", "monitor.check_path=false", "--set", "monitor.stability_check=off"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
    )  # fmt: skip
    assert proc.stdout is not None
    proc.stdout.readline()  # the run's first line: the simulation starts
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    (folder,) = tmp_path.iterdir()
    assert folder.name.endswith("-failed")
    _result, summary = load_run(folder)
    assert summary["status"] == "failed" and 0 < summary["steps"] < 600_000
    assert not list(tmp_path.glob(".*.partial"))


def test_d6_stale_partial_folders_are_cleaned(tmp_path: Path, capsys) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / ".scara_sim1_x.abc.partial"
    stale.mkdir()
    (stale / ".owner").write_text(str(dead.pid))
    (stale / "results.npz").write_bytes(b"trunc")
    ours = tmp_path / ".other.def.partial"
    ours.mkdir()
    (ours / ".owner").write_text(str(os.getppid()))  # a live process: left alone
    rc, _, err = _main(capsys, "run", str(SCARA), "--out", str(tmp_path), *FAST)
    assert rc == 0, err
    assert not stale.exists() and ours.exists()
    assert clean_stale_partials(tmp_path) == []


def test_d6_ctrl_c_acts_within_a_second_whatever_the_substeps(scara_arm) -> None:
    from voltarm.sim.ticks import CHUNK_WORK

    loaded = load_config(SCARA, ["integration.substeps=100000", "duration=20",
                                 "monitor.check_path=false"])  # fmt: skip
    exp = Experiment.build(loaded)
    assert CHUNK_WORK // 100000 == 0  # one tick per call of the compiled loop
    previous = signal.signal(signal.SIGALRM, lambda *a: (_ for _ in ()).throw(KeyboardInterrupt))
    try:
        signal.setitimer(signal.ITIMER_REAL, 1.5)
        start = time.monotonic()
        with pytest.raises(RunInterruptedError) as info:
            exp.run()
        took = time.monotonic() - start
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert took < 1.5 + 1.0, took
    assert info.value.result is not None and len(info.value.result) >= 1


def _listening(port: int) -> list[str]:
    """Local addresses listening on ``port`` (from /proc/net/tcp and tcp6)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            addr, state = fields[1], fields[3]
            host, hexport = addr.rsplit(":", 1)
            if state == "0A" and int(hexport, 16) == port:
                found.append(host)
    return found


def test_d6_d7_meshcat_server_on_localhost_in_its_own_group_and_dies_with_parent() -> None:
    script = (
        "import sys, time\n"
        "from voltarm.viz import start_server\n"
        "vis = start_server()\n"
        "print(vis.window.server_proc.pid, vis.url(), flush=True)\n"
        "time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                              env=_env())  # fmt: skip
    assert parent.stdout is not None
    pid_text, url = parent.stdout.readline().split()
    server = int(pid_text)
    try:
        port = int(re.search(r":(\d+)/", url).group(1))  # type: ignore[union-attr]
        hosts = _listening(port)
        assert hosts, f"nothing listens on {port}"
        assert all(h in ("0100007F",) for h in hosts), hosts  # 127.0.0.1 only, not 0.0.0.0/::
        assert os.getpgid(server) != os.getpgid(parent.pid)
        parent.kill()  # kill -9: the server must not be orphaned
        parent.wait()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                os.kill(server, 0)
            except ProcessLookupError:
                break
            # a zombie is gone too for our purpose
            stat = Path(f"/proc/{server}/stat")
            if stat.exists() and stat.read_text().split()[2] == "Z":
                break
            time.sleep(0.1)
        else:
            pytest.fail("the meshcat server outlived its parent")
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.kill(server, signal.SIGKILL)


# --- d8: size guards ---------------------------------------------------------------------------


def test_d8_long_runs_are_decimated_to_a_bounded_record() -> None:
    exp = Experiment.build(load_config(SCARA, ["duration=3600"]))
    every, kept, full = exp.record_plan()
    assert full > RECORD_BUDGET_BYTES and every > 1 and kept <= RECORD_BUDGET_BYTES
    exp = Experiment.build(load_config(SCARA, ["duration=3600", "outputs.record_every=1",
                                               "sampling_period=0.0001"]))  # fmt: skip
    from voltarm.errors import ConfigError

    with pytest.raises(ConfigError, match="record would take"):
        exp.record_plan()


@pytest.mark.parametrize("compiled", [True, False])
def test_d8_segmented_and_decimated_loop_matches_the_whole(compiled: bool) -> None:
    exp = Experiment.build(load_config(SCARA, ["duration=0.3"]))

    def run(**kw: int):
        return simulate(exp.arm, exp.controller, exp.trajectory, exp.disturbances,
                        duration=0.3, sampling_period=0.001, substeps=exp.substeps, x0=exp.x0,
                        compiled=compiled, **kw)  # fmt: skip

    whole = run()
    parts = run(segment_ticks=37, record_every=7)
    assert len(parts) == 43 and parts.meta["ticks"] == 300
    np.testing.assert_allclose(parts.t, whole.t[::7])
    for name in ("q", "v", "v_cmd", "X_d"):
        np.testing.assert_allclose(parts[name], whole[name][::7], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(parts.final_state, whole.final_state, rtol=1e-12, atol=1e-12)


def test_d8_playback_frame_count_capped(tmp_path: Path, capsys) -> None:
    folder = _results_of_a_run(tmp_path, capsys)
    start = time.monotonic()
    rc, out, err = _main(capsys, "export", str(folder), "--html", str(tmp_path / "p.html"),
                         "--fps", "1e6")  # fmt: skip
    assert rc == 0, err
    assert time.monotonic() - start < 30
    frames = int(re.search(r"(\d+) frames", out).group(1))  # type: ignore[union-attr]
    assert frames <= 51 and "lowered" in err


# --- d9: export never overwrites the run's record ---------------------------------------------


@pytest.mark.parametrize("target", ["results.npz", "summary.json", "config.yaml"])
def test_d9_export_refuses_the_runs_own_files(tmp_path: Path, capsys, target: str) -> None:
    folder = _results_of_a_run(tmp_path, capsys)
    before = _tree(folder)
    rc, _, err = _main(capsys, "export", str(folder), "--html", str(folder / target))
    _one_line_error(rc, err, "would overwrite")
    assert _tree(folder) == before


# --- issue 11 ----------------------------------------------------------------------------------


def test_issue11_run_folder_is_a_whole_record(tmp_path: Path, capsys) -> None:
    src = tmp_path / "src"
    src.mkdir()
    mesh = src / "meshes" / "part.stl"
    mesh.parent.mkdir()
    mesh.write_text("solid p\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.01 0 0\n"
                    "vertex 0 0.01 0\nendloop\nendfacet\nendsolid p\n")  # fmt: skip
    urdf = _urdf_with(src, "<visual>", '<visual><geometry><mesh filename="meshes/part.stl"/>'
                      "</geometry></visual><visual>")  # fmt: skip
    config = _scara_copy(tmp_path)
    rc, _, err = _main(capsys, "run", str(config), "--out", str(tmp_path / "runs"), "--quiet",
                       "--no-figures", "--no-playback", "--set", "duration=0.05",
                       "--set", f"robot.urdf={urdf}", "--set", "motors=null")  # fmt: skip
    assert rc == 0, err
    (folder,) = (tmp_path / "runs").iterdir()
    assert (folder / "robot" / "robot.urdf").is_file()
    motors = yaml.safe_load((folder / "robot" / "motors.yaml").read_text())
    assert set(motors) >= {"R", "L", "Kb", "Km", "J", "B", "r", "v_max"}
    assert list((folder / "robot" / "meshes").iterdir())
    resolved = yaml.safe_load((folder / "config.yaml").read_text())
    assert resolved["outputs"]["record_every"] == "auto" and "path_samples" in resolved["monitor"]
    # the source goes away: export still works from the run folder's own copy
    urdf.unlink()
    mesh.unlink()
    rc, _out, err = _main(capsys, "export", str(folder), "--html", str(tmp_path / "p.html"))
    assert rc == 0, err
    assert (tmp_path / "p.html").stat().st_size > 1000


def test_issue11_sweep_counts_diverged_points(tmp_path: Path, capsys) -> None:
    spec = {"name": "ur", "config": str(CONFIGS / "ur5_circle.yaml"),
            "common": {"duration": 1.0, "monitor.stability_check": "off",
                       # the paper's law and gains by hand, as ur5_circle had before gains: auto
                       "controller.gains": "manual", "controller.kp": 388.0,
                       "controller.kd": 108.0, "controller.null_space.gain": 20.0},
            "grid": {"controller.alpha": [0.05, 0.285]}}  # fmt: skip
    path = tmp_path / "ur.yaml"
    path.write_text(yaml.safe_dump(spec))
    rc, out, err = _main(capsys, "sweep", str(path), "--out", str(tmp_path), "--quiet",
                         "--workers", "1")  # fmt: skip
    assert rc == 0, err
    assert "2 runs: 1 completed, 1 diverged, 0 failed" in out
    table = (tmp_path / "ur" / "table.md").read_text()
    assert "**diverged**" in table and "saturation" in table
    csv_text = (tmp_path / "ur" / "table.csv").read_text()
    assert ",reason," in csv_text.splitlines()[0]
    assert csv_text.rstrip().endswith("# 1 completed, 1 diverged, 0 failed")
    assert (tmp_path / "ur" / "figures" / "tracking_rms_last_half_m.png").is_file()


def test_d8_noise_of_later_segments_is_new_noise() -> None:
    from voltarm.disturbances import Noise

    noise = Noise(2, 1.0, seed=3)
    first = noise.sample(np.arange(0, 100) * 1e-3)
    later = noise.sample(np.arange(100, 200) * 1e-3)
    assert not np.allclose(first, later)
    np.testing.assert_array_equal(first, Noise(2, 1.0, seed=3).sample(np.arange(0, 100) * 1e-3))
