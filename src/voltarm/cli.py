"""The ``voltarm`` command line.

Every error voltarm raises on purpose is printed in one or two lines, without a traceback, and the
command exits with status 2 (input refused before the run, or a run stopped early). A run that
finished its horizon but went unstable (status ``diverged``), ``voltarm check`` predicting an
unstable loop, and ``voltarm run --strict`` refusing one exit with status 3.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from voltarm.capture import quiet_numerics
from voltarm.cli_args import OneLineParser, finite_number, seed_number
from voltarm.errors import ConfigError, UnstableLoopError, VoltarmError
from voltarm.listen import announce_host

#: Exit status of a run that diverged, or of a loop predicted unstable.
EXIT_DIVERGED = 3
#: ``voltarm run`` warns before a run whose record will be larger than this.
RECORD_WARN_BYTES = 200_000_000


def _parse_assignments(items: Sequence[str], what: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"{what} {item!r} is not of the form NAME=VALUE")
        key, value = item.split("=", 1)
        out[key.strip()] = value.strip()
    return out


def _cmd_info(args: argparse.Namespace) -> int:
    import numpy as np

    from voltarm.actuators import MotorBank
    from voltarm.robot import ARMS, Robot

    assignments = _parse_assignments(args.lock, "--lock")
    locked = {k: finite_number(v, f"--lock {k}") for k, v in assignments.items()}
    urdf = Path(args.urdf)
    if args.urdf in ARMS and not urdf.is_file():  # a robot name of example-robot-data
        robot = Robot.from_example_robot_data(args.urdf, args.end_effector, locked or None)
        urdf = robot.urdf_path
    else:
        probe = Robot.from_urdf(urdf, end_effector=_default_frame(urdf), locked_joints=locked)
        ee = args.end_effector or probe.end_effector
        robot = probe if ee == probe.end_effector else Robot.from_urdf(urdf, ee, locked)
    np.set_printoptions(precision=5, suppress=True, linewidth=100)
    given = [finite_number(s, "--q") for s in args.q.split(",")] if args.q else None
    q = robot.neutral() if given is None else np.array(given)
    if q.shape != (robot.nq,):
        raise ConfigError(f"--q needs {robot.nq} comma-separated values, got {q.size}")

    print(f"robot      {robot.name}  ({urdf})")
    print(f"active     {robot.nv} joints; locked: {robot.locked_joints or 'none'}")
    print(f"task frame {robot.end_effector}  (the task point is this frame's origin)")
    hint = robot.axis_hint(q)
    if hint:
        print(f"warning:   {hint[2:]}")
    print()
    w = max([14, *(len(j.name) + 2 for j in robot.joints)])
    wt = max([12, *(len(j.kind) + 2 for j in robot.joints)])
    print(f"{'joint':<{w}}{'type':<{wt}}{'lower':>10}{'upper':>10}{'effort':>10}{'velocity':>10}")
    for j in robot.joints:
        print(
            f"{j.name:<{w}}{j.kind:<{wt}}{j.lower:>10.4g}{j.upper:>10.4g}{j.effort:>10.4g}"
            f"{j.velocity:>10.4g}"
        )
    print()
    print("frames     " + ", ".join(robot.frame_names))
    print()
    # The motors a run uses: the table the config names, else the default sized from the
    # effort limits (a motors.yaml beside the URDF is not read by a run unless named).
    if args.motors:
        motors = MotorBank.from_yaml(args.motors, robot.joint_names)
        print(f"motors ({args.motors})")
    else:
        motors = MotorBank.for_effort_limits(robot.joint_names, [j.effort for j in robot.joints])
        print(
            "motors     the default of a run without a motors: section (the reference motor, "
            "gears sized from the effort limits)"
        )
        beside = urdf.parent / "motors.yaml"
        if beside.is_file():
            print(
                f"           {beside} is used only by a config that names it "
                f"(motors: {beside.name}); voltarm info --motors {beside} shows it"
            )
    print(motors.table())
    print()
    print(f"at q = {q}  [rad, m]")
    print(f"task position X(q) [m]\n{robot.task_position(q)}")
    print(f"D(q) [kg m^2, kg]\n{robot.mass_matrix(q)}")
    print(f"G(q) [N m, N]\n{robot.gravity(q)}")
    return 0


def _motor_table(motors: Any) -> dict[str, Any]:
    """A motor bank as the mapping of a ``motors.yaml``."""
    import numpy as np

    from voltarm.actuators.dc_motor import PARAMETERS

    return {p: np.asarray(getattr(motors, p)).tolist() for p in PARAMETERS} | {
        "joints": list(motors.joint_names)
    }


def _user_urdf(exp: Any) -> Path | None:
    """The experiment's URDF when it is the user's (not an arm of example-robot-data)."""
    return None if exp.loaded.config.robot.name is not None else Path(exp.robot.urdf_path)


def _robot_label(loaded: Any) -> str:
    """The arm as the config names it (``robot.name``, or the URDF file's stem), not the
    ``<robot name>`` inside the URDF (e.g. ``UF_ROBOT`` for an xArm)."""
    sec = loaded.config.robot
    return str(sec.name) if sec.name else Path(sec.urdf).stem


def _write_figures(result: Any, path: Path) -> None:
    from voltarm.analysis.plots import write_figures  # matplotlib: 0.4 s to import

    write_figures(result, path)


def _cmd_run(args: argparse.Namespace) -> int:
    import numpy as np
    from tqdm import tqdm

    from voltarm.analysis import format_table, summary
    from voltarm.config import load_config
    from voltarm.errors import RunInterruptedError, SimulationError
    from voltarm.experiment import Experiment
    from voltarm.interrupts import guarded
    from voltarm.run_record import RunRecord
    from voltarm.runs import FIGURES, PLAYBACK, check_parent, write_products
    from voltarm.sim.stream import segment_ticks
    from voltarm.validation import check_name

    if args.live:
        announce_host(args.host)
    loaded = load_config(args.config, args.set)
    cfg = loaded.config
    check_name(loaded.name, "run name")
    parent = check_parent(Path(args.out) if args.out else (cfg.outputs.dir or Path("runs")))
    exp = Experiment.build(loaded)
    record_every, kept_bytes, full_bytes = exp.record_plan()
    playback = cfg.outputs.playback and not args.no_playback
    if playback or args.live:
        exp.robot.check_geometry("visual")  # a missing mesh is refused now, not after the run
    print(
        f"{loaded.name}: {_robot_label(loaded)} ({exp.robot.nv} joints), controller "
        f"{exp.controller.name}, T = {cfg.sampling_period:g} s, {cfg.duration:g} s "
        f"({exp.ticks} ticks, RK4 x {exp.substeps})",
        flush=True,
    )
    if record_every > 1 and cfg.outputs.record_every == "auto":
        print(
            f"voltarm: warning: the full record would take {full_bytes / 1e6:.0f} MB; keeping "
            f"every {record_every}-th tick ({kept_bytes / 1e6:.0f} MB; set "
            "outputs.record_every to choose)",
            file=sys.stderr, flush=True,
        )  # fmt: skip
    elif kept_bytes > RECORD_WARN_BYTES:
        print(
            f"voltarm: warning: the record will take about {kept_bytes / 1e6:.0f} MB",
            file=sys.stderr, flush=True,
        )  # fmt: skip
    if exp.auto is not None:
        print(f"gains: auto: {exp.auto.rule}", flush=True)
    mode = "strict" if args.strict else cfg.monitor.stability_check
    report = exp.check() if mode != "off" else None
    if report is not None and not report.stable and mode == "strict":
        raise UnstableLoopError(f"refused before the run: {report.reason}")
    if report is not None:
        print(f"check: {report.verdict}", flush=True)
        if report.warns:
            print(f"voltarm: warning: check: {report.verdict}: {report.reason}", file=sys.stderr,
                  flush=True)  # fmt: skip
    from voltarm.warmup import kernels_cached

    if not kernels_cached():
        print(
            "compiling the simulation kernels, first run only (`voltarm warmup` does it ahead)",
            flush=True,
        )
    # The bar starts at the first chunk of ticks, after the kernels are loaded or compiled, so
    # that its rate and remaining time are the simulation's.
    bars: list[Any] = []

    def progress(done: int, total: int) -> None:
        if not bars:
            bar = tqdm(total=total, initial=done, unit="tick", desc=loaded.name, leave=False,
                       file=sys.stderr, disable=args.quiet, mininterval=0.5)  # fmt: skip
            bars.append(bar)
        bars[0].update(done - bars[0].n)

    live = None
    if args.live:
        from voltarm.viz import LiveView, start_server

        desired, _, _ = exp.trajectory.evaluate(
            np.arange(0, min(exp.ticks, 200_000), 10) * cfg.sampling_period
        )
        live = LiveView(exp.robot, desired, vis=start_server(args.host), fps=args.live_fps,
                        q0=exp.x0[: exp.robot.nq], pace=args.live_pace)  # fmt: skip
        print(f"live view: {live.url}", flush=True)

    extras: dict[str, Any] = {"experiment": loaded.name}
    if report is not None:
        extras["check"] = report.as_dict()
    figures_on = cfg.outputs.figures and not args.no_figures
    robot_files = (_user_urdf(exp), _motor_table(exp.motors), tuple(exp.robot.package_dirs))
    wanted = [FIGURES] * figures_on + [PLAYBACK] * playback
    error: SimulationError | None = None
    # From the last segment of the loop until the record is in place, Ctrl-C and SIGTERM are
    # held (they act right after); the record is streamed to the partial folder meanwhile.
    with guarded() as guard, RunRecord(parent, loaded.name, exp.resolved_config(), robot_files,
                                       extras, wanted) as record:  # fmt: skip
        stream = record.stream(on_last=guard.hold)
        try:
            result = exp.run(
                progress=progress,
                on_tick=live.on_tick if live else None,
                on_tick_every=live.TICK_EVERY if live else 1,
                on_segment=stream,
                segment_ticks=segment_ticks(exp.substeps),
            )
        except SimulationError as exc:
            error = exc
            result = exc.result
        finally:
            guard.hold()
            for bar in bars:
                bar.close()
        metrics = {**summary(result), **extras}
        if error is not None:
            metrics["error"] = str(error)
        if len(result) == 0 and PLAYBACK in record.products:
            record.products.remove(PLAYBACK)
        folder = record.finish(result, metrics, error is not None)
    if stream.failed:
        print(f"voltarm: warning: the record was not streamed to disk while the run went: "
              f"{stream.failed}", file=sys.stderr)  # fmt: skip
    products: dict[str, Any] = {}
    if FIGURES in record.products:
        products[FIGURES] = lambda path: _write_figures(result, path)
    if PLAYBACK in record.products:
        from voltarm.viz import export_html

        products[PLAYBACK] = lambda path: export_html(
            result, exp.robot, path, fps=cfg.outputs.playback_fps
        )
    write_products(folder, metrics, products)
    print(format_table(metrics))
    print(
        f"status:     {metrics['status']}"
        + (f" ({metrics['reason']})" if "reason" in metrics else "")
    )
    print(f"run folder: {folder}")
    if (folder / PLAYBACK).is_file():
        print(f"playback:   {folder / PLAYBACK}  (open it in a browser)")
    for name, state in metrics.get("products", {}).items():
        if state != "written":
            print(f"voltarm: warning: {name} not written: {state}", file=sys.stderr)
    if error is not None:
        print(f"voltarm: error: run stopped early: {error}", file=sys.stderr)
        print(f"voltarm: the {len(result)} ticks recorded are kept in {folder}", file=sys.stderr)
        return 130 if isinstance(error, RunInterruptedError) else 2
    if metrics["status"] == "diverged":
        print(f"voltarm: error: the run diverged: {metrics['reason']}", file=sys.stderr)
        return EXIT_DIVERGED
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from voltarm.config import load_config
    from voltarm.experiment import Experiment

    loaded = load_config(args.config, args.set)
    exp = Experiment.build(loaded)
    cfg = loaded.config
    print(
        f"{loaded.name}: {_robot_label(loaded)} ({exp.robot.nv} joints), controller "
        f"{exp.controller.name}, T = {cfg.sampling_period:g} s"
    )
    if exp.auto is not None:
        print(f"gains: auto: {exp.auto.rule}")
    report = exp.check()
    if report is None:
        print(f"check: not available for controller {exp.controller.name!r} (only the paper's)")
        return 0
    print(report.table())
    print(f"verdict: {report.verdict}: {report.reason}")
    print(report.not_modelled_line())
    return EXIT_DIVERGED if report.verdict == "unstable" else 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from voltarm.robot import ARMS, Robot

    rows = []
    for name, entry in ARMS.items():
        robot = Robot.from_example_robot_data(name)
        rows.append(
            (name, str(robot.nv), robot.end_effector, entry.locked_summary, entry.description)
        )
    w = [max(len(r[i]) for r in rows) + 2 for i in range(4)]
    print(f"{'name':<{w[0]}}{'DOF':<{w[1] + 1}}{'task frame':<{w[2]}}{'locked':<{w[3]}}description")
    for name, dof, frame, locked, description in rows:
        print(f"{name:<{w[0]}}{dof:<{w[1] + 1}}{frame:<{w[2]}}{locked:<{w[3]}}{description}")
    print("\nuse one in an experiment with   robot: {name: NAME}   (voltarm info NAME for details)")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from voltarm.study import METRIC_KEYS, _table, compare, format_counts

    study = compare(args.spec, Path(args.out))
    print(_table(study.rows, ["scenario", "variant"], METRIC_KEYS[:6]))
    print(f"compare folder: {study.folder}  ({format_counts(study.rows)})")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from voltarm.study import format_counts, sweep

    study = sweep(args.spec, Path(args.out), scheduler=args.scheduler, workers=args.workers,
                  limit=args.limit, progress=not args.quiet,
                  retry_failed=args.retry_failed)  # fmt: skip
    if (study.folder / "table.md").is_file():
        print((study.folder / "table.md").read_text())
    print(f"sweep folder: {study.folder}  ({format_counts(study.rows)})")
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from voltarm.tune import Objective, format_result, tune

    objective = Objective(aggregate=args.aggregate, saturation_weight=args.saturation_weight,
                          orientation_weight=args.orientation_weight)  # fmt: skip
    result = tune(
        args.config, Path(args.out), args.trials, params=args.param, overrides=args.set,
        scenarios=args.scenario, name=args.name, workers=args.workers, scheduler=args.scheduler,
        seed=args.seed, objective=objective, progress=not args.quiet, log=print,
    )  # fmt: skip
    print(format_result(result))
    print(f"tune folder: {result.folder}")
    if result.best is None:
        from voltarm.tune import failure_summary

        print(f"voltarm: error: {failure_summary(result)}", file=sys.stderr)
        return EXIT_DIVERGED
    print(f"tuned experiment: {result.folder / 'tuned.yaml'}")
    return 0


def _cmd_warmup(args: argparse.Namespace) -> int:
    from voltarm.warmup import warmup

    seconds = warmup(args.config)
    print(f"kernels ready in {seconds:.1f} s; runs load them from the cache from now on")
    return 0


def _run_robot(folder: Path) -> Any:
    """The robot a run folder simulated, rebuilt from its resolved ``config.yaml`` and the copy
    of its URDF in ``robot/`` (so that it works after the source URDF changed or vanished)."""
    from voltarm.config import load_config
    from voltarm.errors import RunDirectoryError
    from voltarm.experiment import build_robot
    from voltarm.runs import CONFIG, ROBOT_URDF

    if not (folder / CONFIG).is_file():
        raise RunDirectoryError(
            f"run folder {str(folder)!r} has no {CONFIG}: cannot rebuild its robot"
        )
    updates: dict[str, str] = {}
    if (folder / ROBOT_URDF).is_file():  # (a link that loops is no file)
        updates = {"robot.urdf": str((folder / ROBOT_URDF).resolve())}
    return build_robot(load_config(folder / CONFIG, updates=updates))


def _check_html_target(html: Path, folder: Path) -> Path:
    """Where ``export --html`` may write: a new or an HTML file in an existing folder, never
    onto the run's own record."""
    from voltarm.errors import RunDirectoryError
    from voltarm.runs import PLAYBACK, run_files

    if html.is_dir():
        raise RunDirectoryError(
            f"--html {str(html)!r} is a folder: give a file name ending in .html"
        )
    if not html.parent.is_dir():
        raise RunDirectoryError(
            f"--html {str(html)!r}: folder {str(html.parent)!r} does not exist (create it first)"
        )
    if not os.access(html.parent, os.W_OK | os.X_OK):
        raise RunDirectoryError(
            f"--html {str(html)!r}: folder {str(html.parent)!r} is not writable"
        )
    from voltarm.paths import resolved, resolved_or_none

    target = resolved(html, "--html", RunDirectoryError)
    own = target in run_files(folder) and target != resolved_or_none(folder / PLAYBACK)
    if own or (html.exists() and html.suffix.lower() not in (".html", ".htm")):
        raise RunDirectoryError(
            f"--html {str(html)!r} would overwrite {'a file of the run' if own else 'a file'} "
            "that is not a playback page: give a new file name ending in .html"
        )
    return html


def _geometry_note(robot: Any, geometry: str) -> None:
    from voltarm.viz.scene import drawable_geometry

    _, note = drawable_geometry(robot, geometry)
    if note:
        print(f"voltarm: note: {note}", file=sys.stderr)


def _cmd_export(args: argparse.Namespace) -> int:
    from voltarm.errors import RunDirectoryError
    from voltarm.paths import resolved_or_none
    from voltarm.runs import PLAYBACK, RESULTS, SUMMARY, load_run, write_products
    from voltarm.sim.record_check import check_matches_robot
    from voltarm.viz import export_html

    folder = Path(args.run_dir)
    result, summary = load_run(folder)
    html = _check_html_target(Path(args.html), folder)
    robot = _run_robot(folder)
    check_matches_robot(result, robot.nq, folder / RESULTS)
    _geometry_note(robot, args.geometry)
    infos: list[Any] = []

    def write(path: Path) -> None:
        try:
            infos.append(export_html(result, robot, path, fps=args.fps, speed=args.speed,
                                     geometry=args.geometry))  # fmt: skip
        except OSError as exc:
            reason = exc.strerror or str(exc)
            raise RunDirectoryError(f"--html {str(html)!r}: cannot write: {reason}") from exc

    if html.resolve() == resolved_or_none(folder / PLAYBACK):  # the run's own: in its summary
        done = write_products(folder, summary if (folder / SUMMARY).is_file() else None,
                              {PLAYBACK: write})  # fmt: skip
        if not infos or done[PLAYBACK] != "written":
            raise RunDirectoryError(f"{html} not written: {done[PLAYBACK]}")
        import dataclasses

        info = dataclasses.replace(infos[0], path=html)
    else:
        write(html)
        info = infos[0]
    print(
        f"wrote {info.path} ({info.size_bytes / 1e6:.2f} MB, {info.frames} frames, "
        f"{info.link_tracks} moving links)"
    )
    if info.note:
        print(f"voltarm: note: {info.note}", file=sys.stderr)
    return 0


def _cmd_play(args: argparse.Namespace) -> int:
    from voltarm.runs import RESULTS, load_run
    from voltarm.sim.record_check import check_matches_robot
    from voltarm.viz import play, start_server

    announce_host(args.host)
    folder = Path(args.run_dir)
    result, _ = load_run(folder)
    robot = _run_robot(folder)
    check_matches_robot(result, robot.nq, folder / RESULTS)
    _geometry_note(robot, args.geometry)
    vis = start_server(args.host)
    print(f"meshcat: {vis.url()}  (Ctrl-C to stop)", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        play(result, robot, vis, speed=args.speed, fps=args.fps, loops=args.loops,
             geometry=args.geometry)  # fmt: skip
    return 0


def _default_frame(urdf: Path) -> str:
    """``tool0`` if the URDF has it, else the last link (the usual tool of a serial chain)."""
    import xml.etree.ElementTree as ET

    from voltarm.errors import MalformedURDFError, URDFNotFoundError

    if not urdf.is_file():
        raise URDFNotFoundError(str(urdf), "no such file")
    try:
        links = [e.get("name", "") for e in ET.parse(urdf).getroot().iter("link")]
    except ET.ParseError as exc:
        raise MalformedURDFError(str(urdf), f"XML does not parse: {exc}") from exc
    if not links:
        raise MalformedURDFError(str(urdf), "no <link> in the description")
    return "tool0" if "tool0" in links else links[-1]


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def _at_least(low: int, meaning: str = "") -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}{meaning}, got {text}")
        return value

    return parse


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


HOST_HELP = (
    "address meshcat's page listens on (default 127.0.0.1: this machine only; an address of "
    "this machine opens it to that network, and exactly 0.0.0.0 or :: to every interface)"
)


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


def _add_set(parser: argparse.ArgumentParser, what: str) -> None:
    """The ``--set KEY.PATH=VALUE`` option of the commands that read an experiment."""
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY.PATH=VALUE",
        help=f"{what}; a path value (robot.urdf, motors, ...) is relative to the config file",
    )  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``voltarm`` command."""
    parser = OneLineParser(
        prog="voltarm",
        description="Simulate and control electrically driven robot manipulators.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    info = sub.add_parser("info", help="print a robot's joints, frames, motors and dynamics")
    info.add_argument("urdf", help="URDF file, or a robot name of `voltarm robots`")
    info.add_argument(
        "--end-effector", help="task frame (default: the robot's, or tool0, or the last link)"
    )
    info.add_argument(
        "--lock", action="append", default=[], metavar="JOINT=VALUE", help="lock a joint"
    )
    info.add_argument(
        "--motors",
        help="motor table YAML (default: the motors a run uses without a motors: section)",
    )
    info.add_argument("--q", help="configuration, comma-separated (default: neutral)")
    info.set_defaults(func=_cmd_info)

    cmp_ = sub.add_parser("compare", help="several controllers or settings on the same scenarios")
    cmp_.add_argument("spec", help="compare spec YAML (see configs/compare_scara.yaml)")
    cmp_.add_argument("--out", default="runs", help="parent folder of the study's folder")
    cmp_.set_defaults(func=_cmd_compare)

    swp = sub.add_parser("sweep", help="a grid or random study over config keys, on Dask")
    swp.add_argument("spec", help="sweep spec YAML (see configs/sweep_scara_jacobian.yaml)")
    swp.add_argument("--out", default="runs", help="parent folder of the sweep's folder")
    swp.add_argument("--scheduler", help="address of an existing Dask scheduler")
    swp.add_argument("--workers", type=_count, help="local worker processes (default: cores)")
    swp.add_argument(
        "--limit", type=_at_least(0), help="run at most N missing points now (0: none)"
    )
    swp.add_argument(
        "--retry-failed", action="store_true",
        help="rerun the points that failed or diverged (default: they are kept as done)",
    )  # fmt: skip
    swp.add_argument("--quiet", action="store_true", help="no progress bar")
    swp.set_defaults(func=_cmd_sweep)

    tun = sub.add_parser("tune", help="search a controller's gains with Optuna, on Dask")
    tun.add_argument("config", help="experiment YAML (see configs/)")
    tun.add_argument(
        "--trials", type=_count, required=True,
        help="trials in all (a rerun with the same --out resumes up to this many)",
    )  # fmt: skip
    tun.add_argument("--out", default="runs", help="parent folder of the tuning's folder")
    where = tun.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_count, help="local worker processes (default: cores)")
    where.add_argument("--scheduler", help="address of an existing Dask scheduler")
    _add_set(tun, "override a config value for every trial (kept in tuned.yaml)")
    tun.add_argument(
        "--param", action="append", default=[], metavar="KEY=LOW:HIGH[:log][:zero]",
        help="a key to search and its range (repeatable; default: controller kp, kd, alpha)",
    )  # fmt: skip
    tun.add_argument(
        "--scenario", action="append", default=[], metavar="KEY=VALUE,... | FILE.yaml",
        help="an uncertainty scenario every trial also runs (repeatable; robust tuning)",
    )  # fmt: skip
    tun.add_argument("--aggregate", choices=("worst", "mean"), default="worst",
                     help="objective over the scenarios (default: worst)")  # fmt: skip
    tun.add_argument("--saturation-weight", type=_non_negative, default=1.0,
                     help="w in rms * (1 + w * saturation_fraction) (default: 1)")  # fmt: skip
    tun.add_argument(
        "--orientation-weight", type=_non_negative, default=1.0,
        help="m/rad of orientation error added for pose tasks (default: 1)",
    )  # fmt: skip
    tun.add_argument("--seed", type=seed_number, default=0, help="seed of the TPE sampler")
    tun.add_argument("--name", help="folder name (default: the experiment's name)")
    tun.add_argument("--quiet", action="store_true", help="no progress bar")
    tun.set_defaults(func=_cmd_tune)

    robots = sub.add_parser("robots", help="list the arms of example-robot-data voltarm knows")
    robots.set_defaults(func=_cmd_robots)

    run = sub.add_parser("run", help="run a YAML experiment and write a new run folder")
    run.add_argument("config", help="experiment YAML (see configs/)")
    run.add_argument(
        "--out", help="folder that holds the run folders (default: outputs.dir or runs/)"
    )
    _add_set(run, "override a config value, e.g. --set controller.alpha=0 (--set robot.urdf=FILE "
             "replaces robot.name)")  # fmt: skip
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.add_argument("--no-playback", action="store_true", help="skip playback.html")
    run.add_argument("--live", action="store_true", help="stream the run to a meshcat server")
    run.add_argument("--live-fps", type=_positive, default=15.0,
                     help="live frames per wall second")  # fmt: skip
    run.add_argument("--host", default="127.0.0.1", help=HOST_HELP)
    run.add_argument(
        "--live-pace", type=_non_negative, default=1.0,
        help="live view: simulated seconds per wall second (1: real time; 0: as fast as it runs)",
    )  # fmt: skip
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument(
        "--strict", action="store_true",
        help="refuse the run (exit 3) when the linearised loop is predicted unstable",
    )  # fmt: skip
    run.set_defaults(func=_cmd_run)

    from voltarm.commands import figures, recover

    figures.add_parser(sub)
    recover.add_parser(sub)

    wup = sub.add_parser(
        "warmup", help="compile the simulation kernels now (the first run does it otherwise)"
    )
    wup.add_argument("config", nargs="?", help="experiment YAML (default: a small built-in one)")
    wup.set_defaults(func=_cmd_warmup)

    chk = sub.add_parser(
        "check", help="predict from the linearised sampled-data loop whether a run will be stable"
    )
    chk.add_argument("config", help="experiment YAML (see configs/)")
    _add_set(chk, "override a config value, e.g. --set controller.gains=auto")
    chk.set_defaults(func=_cmd_check)

    for name, helptext in (
        ("play", "play a saved run on a meshcat server, looping until stopped"),
        ("export", "write a self-contained playback HTML file of a saved run"),
    ):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("run_dir", help="a run folder written by `voltarm run`")
        p.add_argument(
            "--speed", type=_positive, default=1.0, help="playback speed (1 = real time)"
        )
        p.add_argument("--fps", type=_positive, default=30.0, help="frames per simulated second")
        p.add_argument(
            "--geometry", choices=("visual", "collision"), default="visual",
            help="meshes to draw (collision meshes are lighter)",
        )  # fmt: skip
        if name == "play":
            p.add_argument("--loops", type=_at_least(0, " (0: forever)"), default=0,
                           help="number of loops (0: forever)")  # fmt: skip
            p.add_argument("--host", default="127.0.0.1", help=HOST_HELP)
            p.set_defaults(func=_cmd_play)
        else:
            p.add_argument("--html", required=True, help="output file")
            p.set_defaults(func=_cmd_export)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``voltarm`` console script."""
    from voltarm.interrupts import install

    parser = build_parser()
    args = parser.parse_args(argv)
    restore = install()  # Ctrl-C and SIGTERM: KeyboardInterrupt, held while a record is placed
    try:
        with quiet_numerics():  # voltarm says what numpy's warnings lead to, in its words
            return int(args.func(args))
    except UnstableLoopError as exc:
        print(f"voltarm: error: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except VoltarmError as exc:
        print(f"voltarm: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("voltarm: interrupted", file=sys.stderr)
        return 130
    finally:
        restore()


if __name__ == "__main__":
    sys.exit(main())
