"""The studies reference (``docs/studies.md``), rendered from the spec models and the command line.

The keys of a ``compare`` and a ``sweep`` spec (and a sweep's Monte Carlo ``samples:``) come from
the pydantic models of :mod:`voltarm.studies.spec`, as ``docs/config.md`` comes from the
experiment's schema; the shipped specs are quoted as examples; the options of ``voltarm tune``
come from its argument parser. Rewrite the committed page with::

    python -m voltarm.studies_reference docs/studies.md

(without an argument it prints the page); ``tests/test_docs.py`` fails when the page and the
code disagree.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from pathlib import Path

#: The command that rewrites the committed page (quoted by the test that compares them).
COMMAND = "python -m voltarm.studies_reference docs/studies.md"
#: The repository's configs, quoted as examples.
CONFIGS = Path(__file__).resolve().parents[2] / "configs"

_HEADER = """\
# Studies: compare, sweep, Monte Carlo, tune

<!-- Generated from the spec models and the command line by `{command}`; do not edit by hand.
     tests/test_docs.py fails when this page and the code disagree. -->

A study is many runs of experiments (each an experiment config, [config.md](config.md), plus
`{{dotted.key: value}}` updates; a key may name a whole section, as `--set controller={{...}}`
does). Every spec refuses unknown keys; paths in a spec are relative to the spec file. A study
writes a folder of its own under `--out` (default `runs/`), never through a link and never into
a run folder; `sweep` and `tune` resume when run again with the same `--out`, and refuse to resume
a folder whose experiment files changed (every file a run reads is hashed by content). Each
study's table is written as `table.md`, `table.csv` and `table.tex` (LaTeX with booktabs' rules,
errors in mm, for a paper); a run that did not complete has its metrics in parentheses and a
`ran` column. The same studies from Python: `voltarm.study.compare`,
`voltarm.study.sweep`, `voltarm.tune.tune` ([python.md](python.md)).
"""

_COMPARE = """\
## Compare: `voltarm compare SPEC [--out DIR]`

Every pair of a scenario and a variant is one run, in turn, in this process. The folder
`<out>/<name>_<date-time>/` holds `spec.yaml`, the table, each run's record
(`<scenario>__<variant>.npz`, every `record_every`-th tick) and `figures/` (per scenario: the
tracking error and the voltages of every variant overlaid, and with `motors.thermal` the
hottest winding's temperature, its resistance and the error over time).

Example, `configs/compare_scara.yaml`:
"""

_SWEEP = """\
## Sweep: `voltarm sweep SPEC`

`voltarm sweep SPEC [--out DIR] [--workers N | --scheduler ADDRESS] [--limit N] [--retry-failed]`.
The points of a grid (every combination) or of a seeded sample run in parallel on Dask
distributed: a local cluster on this machine's cores, on loopback and without a dashboard, or
an existing scheduler. Each finished point is written at once to `points/<id>.json` (its
metrics) and `points/<id>.npz` (its signals at every `record_every`-th tick, at most
{max_rows} rows), so an interrupted sweep resumes where it stopped; `--retry-failed` runs the
failed points again. At the end: the table, `study.json` and a figure of each metric against
the swept keys. `voltarm plot POINT_OR_FOLDER --signal e` overlays recorded signals of points
and runs.

Example, `configs/sweep_scara_jacobian.yaml`:
"""

_MONTECARLO = """\
## Monte Carlo: a sweep with `samples:`

A sweep whose spec has `samples:` draws `n` samples of the given distributions (beside a grid, or
instead of one) and runs each `variant` on the same samples. Draws are reproducible from the
seed, prefix-stable (a larger `n` keeps the first samples, so a study grows by resuming), and
independent of the order the keys are written in: unit values from numpy's seeded `Generator`
(`method: random`) or scipy's scrambled Sobol' sequence (`method: sobol`; `n` a power of two),
then each distribution's inverse CDF. Before anything runs, each variant is built at every
distribution's middle and bounds, so a key the experiment does not take or a bound it refuses is
named at once. With `success:` the study gives, per variant, the success probability (a sample
succeeds when its status is `completed` and the metric is within the bound) with its 95 %
Wilson interval, the 5th, 50th and 95th percentiles of every metric over completed runs, and the
worst samples with their drawn values, in `study.json` (`success_probability`, `success_ci95`)
and in two figures, `success_cdf.png` and `success_scatter.png`.

The distributions of `samples.keys` (each written `{{kind: args}}`):

{distributions}

Example, `configs/sweep_montecarlo_scara.yaml`:
"""

_TUNE = """\
## Tune: `voltarm tune CONFIG --trials N`

Optuna's TPE sampler searches the controller's gains (or the keys of `--param`); the
configuration's own values are the first trial; every trial runs once per scenario, each run a
Dask task; trials are asked `--batch` at a time and told in the order asked, so a seed gives the
same trials on any number of workers. The folder `<out>/<name>/` holds the Optuna journal (a
rerun with the same `--out` resumes it), the trials' table, a figure of the search and
`tuned.yaml` (the best trial's config; not written when no trial completes). The objective and
its defaults are in [gains.md](gains.md), section 6.

A scenario file (`--scenario FILE.yaml`) maps names to updates, e.g.:

```yaml
nominal: {{}}
heavy: {{uncertainty.payload_mass: 2.0}}
slow_motors: {{uncertainty.motor_scale: {{R: 1.3, Km: 0.8}}}}
```

The options, from the command's parser:

{options}
"""


def _quote(name: str) -> Iterator[str]:
    """A shipped spec, verbatim, as a YAML block."""
    yield "```yaml"
    yield (CONFIGS / name).read_text(encoding="utf-8").rstrip()
    yield "```"
    yield ""


def _options(parser: argparse.ArgumentParser) -> str:
    """The parser's arguments as a table (option, default, help)."""
    rows = ["| option | default | meaning |", "|---|---|---|"]
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        name = ", ".join(f"`{o}`" for o in action.option_strings) or f"`{action.dest.upper()}`"
        if action.metavar and action.option_strings:
            name += f" `{action.metavar}`".replace("|", "\\|")
        default = action.default
        unset = default is None or default is False or default == [] or default == "==SUPPRESS=="
        shown = "" if unset else f"`{default}`"
        text = " ".join((action.help or "").split()).replace("|", "\\|")
        rows.append(f"| {name} | {shown} | {text} |")
    return "\n".join(rows)


def _tune_parser() -> argparse.ArgumentParser:
    from voltarm.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    parser = sub.choices["tune"]
    assert isinstance(parser, argparse.ArgumentParser)
    return parser


def render() -> str:
    """The whole page as markdown."""
    from voltarm.config.reference import model_section
    from voltarm.studies.point_records import MAX_ROWS
    from voltarm.studies.samples import DISTRIBUTIONS
    from voltarm.studies.spec import CompareSpec, SweepSpec

    lines = [_HEADER.format(command=COMMAND), _COMPARE]
    lines += [*_quote("compare_scara.yaml"), *model_section(CompareSpec, "compare spec", 3)]
    lines += [_SWEEP.format(max_rows=MAX_ROWS), *_quote("sweep_scara_jacobian.yaml")]
    lines += list(model_section(SweepSpec, "sweep spec", 3))
    table = "\n".join(f"- `{kind}`: {args}" for kind, args in DISTRIBUTIONS.items())
    lines += [_MONTECARLO.format(distributions=table), *_quote("sweep_montecarlo_scara.yaml")]
    lines.append(_TUNE.format(options=_options(_tune_parser())))
    return "\n".join(lines).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    """Print the page, or write it to the file given as the only argument."""
    args = sys.argv[1:] if argv is None else argv
    text = render()
    if args:
        Path(args[0]).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
