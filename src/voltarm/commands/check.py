"""``voltarm check CONFIG``: predict from the linearised sampled-data loop whether a run will be
stable (:meth:`voltarm.experiment.Experiment.check`), without running it; exit 3 when the
verdict is ``unstable``."""

from __future__ import annotations

import argparse
from typing import Any

from voltarm.cli_args import EXIT_DIVERGED, add_set


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser(
        "check", help="predict from the linearised sampled-data loop whether a run will be stable"
    )
    p.add_argument("config", help="experiment YAML (see configs/)")
    add_set(p, "override a config value, e.g. --set controller.gains=auto")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the experiment, the check's findings, its verdict and what it does not model."""
    from voltarm.compile_ahead import enabled

    with enabled():  # a first run compiles its kernels on two cores
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from voltarm.config import load_config
    from voltarm.experiment import Experiment

    loaded = load_config(args.config, args.set)
    exp = Experiment.build(loaded)
    print(
        f"{loaded.name}: {loaded.robot_label} ({exp.robot.nv} joints), controller "
        f"{exp.controller.name}, T = {loaded.config.sampling_period:g} s"
    )
    if exp.auto is not None:
        print(f"gains: auto: {exp.auto.rule}")
    report = exp.check()
    if report is None:
        print(f"check: not available for controller {exp.controller.name!r}")
        return 0
    print(report.table())
    print(f"verdict: {report.verdict}: {report.reason}")
    print(report.not_modelled_line())
    return EXIT_DIVERGED if report.verdict == "unstable" else 0
