"""``voltarm tune CONFIG --trials N``: search a controller's gains with Optuna, the trials on
Dask (:mod:`voltarm.studies.tuner`); a rerun with more trials resumes the search."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from voltarm.cli_args import (
    EXIT_DIVERGED,
    TUNE_BATCH,
    add_set,
    count,
    non_negative_number,
    seed_number,
)


def add_parser(sub: Any) -> None:
    """Register the sub-command."""
    p = sub.add_parser("tune", help="search a controller's gains with Optuna, on Dask")
    p.add_argument("config", help="experiment YAML (see configs/)")
    p.add_argument(
        "--trials", type=count, required=True,
        help="trials in all (a rerun with the same --out resumes up to this many)",
    )  # fmt: skip
    p.add_argument("--out", default="runs", help="parent folder of the tuning's folder")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=count, help="local worker processes (default: cores)")
    where.add_argument("--scheduler", help="address of an existing Dask scheduler")
    add_set(p, "override a config value for every trial (kept in tuned.yaml)")
    p.add_argument(
        "--param", action="append", default=[], metavar="KEY=LOW:HIGH[:log][:zero]",
        help="a key to search and its range (repeatable; default: controller kp, kd, alpha)",
    )  # fmt: skip
    p.add_argument(
        "--scenario", action="append", default=[], metavar="KEY=VALUE,... | FILE.yaml",
        help="config updates every trial runs on, each its own run (repeatable; robust "
        "tuning: the trial scores the worst or the mean of its scenarios)",
    )  # fmt: skip
    p.add_argument("--aggregate", choices=("worst", "mean"), default="worst",
                   help="objective over the scenarios (default: worst)")  # fmt: skip
    p.add_argument(
        "--saturation-weight", type=non_negative_number, default=1.0,
        help="w in error * (1 + w * (saturation_fraction + overdrive beyond v_max)) "
        "(default: 1)",
    )  # fmt: skip
    p.add_argument(
        "--orientation-weight", type=non_negative_number, default=1.0,
        help="m/rad of orientation error added for pose tasks (default: 1)",
    )  # fmt: skip
    p.add_argument("--seed", type=seed_number, default=0, help="seed of the TPE sampler")
    p.add_argument(
        "--batch", type=count, default=TUNE_BATCH,
        help=f"trials asked at a time, run in parallel and told in the order asked (default: "
        f"{TUNE_BATCH}); the same --seed and --batch give the same trials on any number of workers",
    )  # fmt: skip
    p.add_argument("--name", help="folder name (default: the experiment's name)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Tune; print the start and best values and where ``tuned.yaml`` is (exit 3: no trial
    completed)."""
    from voltarm.studies.tune_objective import Objective
    from voltarm.studies.tune_outputs import failure_summary, format_result
    from voltarm.studies.tuner import tune

    objective = Objective(aggregate=args.aggregate, saturation_weight=args.saturation_weight,
                          orientation_weight=args.orientation_weight)  # fmt: skip
    result = tune(
        args.config, Path(args.out), args.trials, params=args.param, overrides=args.set,
        scenarios=args.scenario, name=args.name, workers=args.workers, scheduler=args.scheduler,
        seed=args.seed, objective=objective, progress=not args.quiet, log=print,
        batch=args.batch,
    )  # fmt: skip
    print(format_result(result))
    print(f"tune folder: {result.folder}")
    if result.best is None:
        print(f"voltarm: error: {failure_summary(result)}", file=sys.stderr)
        return EXIT_DIVERGED
    print(f"tuned experiment: {result.folder / 'tuned.yaml'}")
    return 0
