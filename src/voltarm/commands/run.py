"""``voltarm run CONFIG``: one experiment, simulated and written into a new run folder.

Before the loop: the config is loaded and built, the run's name, ``--out`` and (for the
playback or the live view) the URDF's meshes are checked, and the closed loop is checked
(:meth:`voltarm.experiment.Experiment.check`; ``--strict`` refuses a loop predicted unstable,
exit 3). During it: a progress bar, the live view, and the record streamed into the partial
folder (:class:`voltarm.run_record.RunRecord`). From the end of the loop until the record is in
place, Ctrl-C and SIGTERM are held (:func:`voltarm.interrupts.guarded`) and act right after.
Then the figures and ``playback.html`` are written one by one, and the summary is printed.
Exit status: 0, 2 for a run stopped early (kept as ``-failed``), 3 for a run that diverged, 130
for one stopped by Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from voltarm.cli_args import (
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_REFUSED,
    HOST_HELP,
    add_set,
    non_negative_number,
    positive_number,
)
from voltarm.listen import announce_host

#: ``voltarm run`` warns before a run whose record will be larger than this.
RECORD_WARN_BYTES = 200_000_000


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("run", help="run a YAML experiment and write a new run folder")
    p.add_argument("config", help="experiment YAML (see configs/)")
    p.add_argument(
        "--out", help="folder that holds the run folders (default: outputs.dir or runs/)"
    )
    add_set(p, "override a config value, e.g. --set controller.alpha=0 (--set robot.urdf=FILE "
            "replaces robot.name)")  # fmt: skip
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--no-playback", action="store_true", help="skip playback.html")
    p.add_argument("--live", action="store_true", help="stream the run to a meshcat server")
    p.add_argument("--live-fps", type=positive_number, default=15.0,
                   help="live frames per wall second")  # fmt: skip
    p.add_argument("--host", default="127.0.0.1", help=HOST_HELP)
    p.add_argument(
        "--live-pace", type=non_negative_number, default=1.0,
        help="live view: simulated seconds per wall second (1: real time; 0: as fast as it runs)",
    )  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--strict", action="store_true",
        help="refuse the run (exit 3) when the linearised loop is predicted unstable",
    )  # fmt: skip
    p.set_defaults(func=run)


@dataclass
class _Run:
    """What the loop left: the record, its metrics, the folder it is in, the products still to
    write, the error that stopped it early (if any), and why the stream failed (if it did)."""

    result: Any
    metrics: dict[str, Any]
    folder: Path
    products: list[str]
    error: Exception | None
    stream_failed: str | None


def run(args: argparse.Namespace) -> int:
    """Check, simulate, record, write the products and print the summary; the exit status."""
    from voltarm.compile_ahead import enabled

    with enabled():  # a first run compiles its kernels on two cores
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from voltarm.config import load_config
    from voltarm.experiment import Experiment
    from voltarm.runs import FIGURES, PLAYBACK, check_parent
    from voltarm.validation import check_name

    if args.live:
        announce_host(args.host)
    loaded = load_config(args.config, args.set)
    cfg = loaded.config
    check_name(loaded.name, "run name")
    out = Path(args.out) if args.out else (cfg.outputs.dir or Path("runs"))
    parent = check_parent(out, create=False)  # made with the run's folder: none if refused
    exp = Experiment.build(loaded)
    plan = exp.record_plan()  # a record too large is refused now
    playback = cfg.outputs.playback and not args.no_playback
    if playback or args.live:
        exp.robot.check_geometry("visual")  # a missing mesh is refused now, not after the run
    _announce(loaded, exp, plan)
    report = _check_before(exp, args.strict)
    extras: dict[str, Any] = {"experiment": loaded.name}
    if report is not None:
        extras["check"] = report.as_dict()
    figures = cfg.outputs.figures and not args.no_figures
    wanted = [FIGURES] * figures + [PLAYBACK] * playback
    done = _simulate(exp, args, parent, extras, wanted)
    if done.stream_failed:
        print(f"voltarm: warning: the record was not streamed to disk while the run went: "
              f"{done.stream_failed}", file=sys.stderr)  # fmt: skip
    _write_products(exp, done)
    return _report(done)


def _announce(loaded: Any, exp: Any, plan: tuple[int, int, int]) -> None:
    """The experiment in one line, a warning for a large record (``plan``:
    :meth:`~voltarm.experiment.Experiment.record_plan`), and the rule of ``gains: auto``."""
    cfg = loaded.config
    record_every, kept_bytes, full_bytes = plan
    print(
        f"{loaded.name}: {loaded.robot_label} ({exp.robot.nv} joints), controller "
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


def _check_before(exp: Any, strict: bool) -> Any:
    """The check before the run (None with ``monitor.stability_check: off``): its verdict
    printed, a warning when it warns; an unstable loop refused under ``--strict``."""
    from voltarm.errors import UnstableLoopError

    mode = "strict" if strict else exp.loaded.config.monitor.stability_check
    report = exp.check() if mode != "off" else None
    if report is not None and not report.stable and mode == "strict":
        raise UnstableLoopError(f"refused before the run: {report.reason}")
    if report is not None:
        print(f"check: {report.verdict}", flush=True)
        if report.warns:
            print(f"voltarm: warning: check: {report.verdict}: {report.reason}", file=sys.stderr,
                  flush=True)  # fmt: skip
    return report


class _ProgressBar:
    """The progress of the ticks, started at the first chunk (after the kernels are loaded or
    compiled), so that its rate and remaining time are the simulation's."""

    def __init__(self, name: str, quiet: bool) -> None:
        self._name, self._quiet = name, quiet
        self._bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None:
            from voltarm.progress import progress_bar  # a bar on a terminal, lines in a log

            self._bar = progress_bar(total=total, initial=done, unit="tick", desc=self._name,
                                     leave=False, file=sys.stderr, disable=self._quiet,
                                     mininterval=0.5)  # fmt: skip
        self._bar.update(done - self._bar.n)

    def close(self) -> None:
        """Close the bar, if it started."""
        if self._bar is not None:
            self._bar.close()


def _live_view(exp: Any, args: argparse.Namespace) -> Any:
    """The meshcat server of ``--live`` with the desired path drawn; its address printed."""
    import numpy as np

    from voltarm.viz import LiveView, start_server

    T = exp.loaded.config.sampling_period
    desired, _, _ = exp.trajectory.evaluate(np.arange(0, min(exp.ticks, 200_000), 10) * T)
    live = LiveView(exp.robot, desired, vis=start_server(args.host), fps=args.live_fps,
                    q0=exp.x0[: exp.robot.nq], pace=args.live_pace)  # fmt: skip
    print(f"live view: {live.url}", flush=True)
    return live


def _simulate(exp: Any, args: argparse.Namespace, parent: Path, extras: dict[str, Any],
              wanted: list[str]) -> _Run:  # fmt: skip
    """Run the loop into a :class:`~voltarm.run_record.RunRecord` and put the record in place.

    From the last segment of the loop until the record is in place, Ctrl-C and SIGTERM are
    held (they act right after); the record is streamed to the partial folder meanwhile.
    """
    from voltarm.analysis import summary
    from voltarm.errors import SimulationError
    from voltarm.interrupts import guarded
    from voltarm.run_record import RunRecord
    from voltarm.runs import PLAYBACK
    from voltarm.sim.stream import segment_ticks
    from voltarm.warmup import kernels_cached

    loaded = exp.loaded
    if not kernels_cached():
        print(
            "compiling the simulation kernels, first run only (`voltarm warmup` does it ahead)",
            flush=True,
        )
    progress = _ProgressBar(loaded.name, args.quiet)
    live = _live_view(exp, args) if args.live else None
    error: SimulationError | None = None
    config, robot_files = exp.resolved_config(), exp.robot_files()
    with guarded() as guard, RunRecord(parent, loaded.name, config, robot_files, extras,
                                       wanted) as record:  # fmt: skip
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
            progress.close()
        metrics = {**summary(result), **extras}
        if error is not None:
            metrics["error"] = str(error)
        if len(result) == 0 and PLAYBACK in record.products:
            record.products.remove(PLAYBACK)
        folder = record.finish(result, metrics, error is not None)
    return _Run(result, metrics, folder, record.products, error, stream.failed)


def _write_products(exp: Any, done: _Run) -> None:
    """The figures and ``playback.html`` the record still lacks, each aside and renamed into
    place, each recorded in ``summary.json``."""
    from voltarm.runs import FIGURES, PLAYBACK, write_products

    result = done.result
    products: dict[str, Any] = {}
    if FIGURES in done.products:

        def figures(path: Path) -> None:
            from voltarm.analysis.figures import write_figures  # matplotlib: 0.4 s to import
            from voltarm.commands.figures import style_of

            write_figures(result, path, style_of(exp.loaded.config.outputs))

        products[FIGURES] = figures
    if PLAYBACK in done.products:
        from voltarm.viz import export_html

        fps = exp.loaded.config.outputs.playback_fps
        products[PLAYBACK] = lambda path: export_html(result, exp.robot, path, fps=fps)
    write_products(done.folder, done.metrics, products)


def _report(done: _Run) -> int:
    """Print the summary table, the status, the folder and the products not written; return
    the exit status."""
    from voltarm.analysis import format_table
    from voltarm.errors import RunInterruptedError
    from voltarm.runs import PLAYBACK

    metrics, folder = done.metrics, done.folder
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
    if done.error is not None:
        print(f"voltarm: error: run stopped early: {done.error}", file=sys.stderr)
        print(f"voltarm: the {len(done.result)} ticks recorded are kept in {folder}",
              file=sys.stderr)  # fmt: skip
        interrupted = isinstance(done.error, RunInterruptedError)
        return EXIT_INTERRUPTED if interrupted else EXIT_REFUSED
    if metrics["status"] == "diverged":
        print(f"voltarm: error: the run diverged: {metrics['reason']}", file=sys.stderr)
        return EXIT_DIVERGED
    return 0
