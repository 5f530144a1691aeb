"""``voltarm size CONFIG``: a motor of the catalogue and a standard gear for every joint of the
arm on the config's path (:mod:`voltarm.sizing`); prints the table and, with ``--out``, writes
the motor table that ``voltarm run`` takes (``motors: FILE``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from voltarm.cli_args import add_set


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser(
        "size", help="choose a catalogue motor and a gear per joint for the config's path"
    )
    p.add_argument("config", help="experiment YAML (see configs/)")
    p.add_argument("--margin", type=float, default=0.2,
                   help="share of the voltage, continuous current and temperature rise to keep "
                        "spare (default 0.2)")  # fmt: skip
    p.add_argument("--out", type=Path, default=None, help="write the motor table to this file")
    add_set(p, "override a config value, e.g. --set duration=6")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Size the motors, print the table, write the motor table."""
    from voltarm.config import load_config
    from voltarm.errors import ConfigError
    from voltarm.experiment import Experiment
    from voltarm.sizing import motor_table, size, table

    if not 0.0 <= args.margin < 1.0:
        raise ConfigError(f"--margin: {args.margin:g}; give a share from 0 to below 1")
    loaded = load_config(args.config, args.set)
    exp = Experiment.build(loaded)
    options = size(exp, args.margin)
    print(f"{loaded.name}: {loaded.robot_label} ({exp.robot.nv} joints), the path of "
          f"{loaded.config.duration:g} s")  # fmt: skip
    print(table(exp, options, args.margin))
    names = ", ".join(o.motor for o in options)
    gears = ", ".join(f"{o.r:.6g}" for o in options)
    print(f"as catalogue motors: motors: {{motor: [{names}], r: [{gears}]}}")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(motor_table(exp, options), encoding="utf-8")
        print(f"motor table: {args.out} (motors: {args.out} in an experiment)")
    return 0
