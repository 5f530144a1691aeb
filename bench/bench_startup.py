"""What the user waits for, end to end (issue 14): the first run after an install, a warm run
without and with figures and playback, ``voltarm --help``, ``import voltarm.cli``, a sweep's
workers, and the test suite.

Every command runs in a fresh process, from a temporary folder, as a user would type it
(``voltarm`` as ``python -m voltarm.cli``, the measured checkout's own entry point). The
first run gets empty caches (numba's ``NUMBA_CACHE_DIR`` and voltarm's URDF cache point at new
temporary folders; numba honours ``NUMBA_CACHE_DIR`` whatever voltarm's version, so a checkout
from before the change is measured the same way). Medians of ``--repeat`` runs; the machine's
load average is printed with them, since shared machines make single timings noisy.

    python bench/bench_startup.py --json after.json                      # this checkout
    python bench/bench_startup.py --root /path/to/old/checkout --json before.json
    python bench/bench_startup.py --compare before.json after.json       # the table

``bench/results/startup_{before,after}.json`` are issue 14's measurements (before: the
checkout at 3f89613; after: this branch), on a 2-core machine shared with other jobs;
``bench/results/startup_issue19.json`` issue 19's (before: 7bf9de6, after: its start-up
branch, measured in turn; ``--compare`` prints them). ``bench/results/startup_issue19b.json``:
issue 19 item 7 again, measured in turn at a load of 1.3 to 2.3 (main at 27e1b02; the branch
issue19-startup, one kernel for the derivative and ``psi``; and a throwaway experiment on that
branch with ``electric_derivative_into`` compiled once as a kernel of its own instead of inlined
five times, not committed). ``bench/results/startup_issue19c.json``: 27e1b02 against 5226d4a
(LuGre and the housing node added, RK4's derivative from one call site) in turn at a load of 1.
``bench/results/startup_issue19d.json``: 40bd682 against the first run on two cores
(:mod:`voltarm.compile_ahead`), in turn at a load of 0.5 to 2; ``startup_issue19e.json`` the
same again with the sweeps, three first runs each, at a load of 0.8 to 2 (the shared machine
slower: 40bd682's first runs took 27.6 to 34.1 s).
    python bench/bench_startup.py --tests="-q -n auto"                   # also the test suite

Each command's CPU time (user + system, of the command and its children) is kept beside its wall
time: a command that waits for a core shows it in the wall time only (on a shared machine both
still move with the others' load: a busy sibling core slows the CPU too).
The measured checkout's sources are compiled to bytecode first (``compileall``), as ``pip
install`` does: an environment with ``PYTHONDONTWRITEBYTECODE`` set (as some are) would
otherwise compile voltarm's modules from source on every run (``--no-bytecode`` to measure that).

    python bench/bench_startup.py --phases 7 --no-sweeps --json after.json   # where a warm run goes
    python bench/bench_startup.py --root /tmp/before --root . --no-sweeps --json both.json

Several ``--root`` are measured in turn (each measurement's round for every checkout, then the
next round), so that a before and an after see the same load.

``--phases N`` runs the warm run N more times in one process each, and says where its time goes:
imports, the first call of each compiled kernel (loading it from numba's cache, or compiling
it), the rest (config, build, check, simulation, record), and how many kernels it compiled
(none, when every kernel is cached).

Not a test: timings depend on the machine.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parents[1]

ROWS = [
    ("first_run", "first `voltarm run scara_sim1.yaml --no-figures --no-playback`, empty caches"),
    ("warm_run", "the same run again"),
    ("warm_run_full", "the same run again with figures and playback.html"),
    ("help", "`voltarm --help`"),
    ("import_cli", "`python -c 'import voltarm.cli'`"),
    ("sweep_cold_first_point", "sweep, empty cache: a worker's first point (median over workers)"),
    ("sweep_cold_total", "sweep, empty cache: `voltarm sweep` end to end (21 points, 2 workers)"),
    ("sweep_warm_total", "sweep, warm: `voltarm sweep` end to end (21 points, 2 workers)"),
    ("sweep_points_per_s", "sweep, warm: points per second per worker (steady state)"),
    ("sweep_overhead", "sweep, warm: time between a worker's points minus the loop's time"),
    ("tests", "the test suite"),
]

#: Where a warm run goes (``--phases``), in one process.
PHASE_ROWS = [
    ("total", "the warm run, in one process (after the interpreter's start)"),
    ("imports", "imports (outside the kernels' first calls)"),
    ("kernel_loads", "first calls of the compiled kernels (load from the cache, or compile)"),
    ("rest", "the rest: config, build, check, simulation, record"),
    ("kernels_called", "compiled kernels called from Python"),
    ("kernels_compiled", "kernels compiled (0: all cached)"),
]

#: The child of ``--phases``: one warm run of ``voltarm run`` (argv) in this process. It times
#: the imports (outside the kernels' first calls), the first calls of numba's dispatchers (with
#: what they import), and counts numba's compilations; prints JSON last.
PHASES_CHILD = """
import contextlib, importlib._bootstrap as bootstrap, io, json, sys, time
t0 = time.perf_counter()
state = {"imports": 0.0, "loads": 0.0, "called": 0, "compiled": 0, "in_import": 0, "in_load": 0}
find_and_load = bootstrap._find_and_load
def timed_import(*args, **kws):
    outer = state["in_import"] == 0 and state["in_load"] == 0
    state["in_import"] += 1
    start = time.perf_counter()
    try:
        return find_and_load(*args, **kws)
    finally:
        state["in_import"] -= 1
        if outer:
            state["imports"] += time.perf_counter() - start
bootstrap._find_and_load = timed_import
from numba.core import event
from numba.core.dispatcher import Dispatcher
first_call = Dispatcher._compile_for_args
def timed_first_call(self, *args, **kws):
    outer = state["in_load"] == 0
    state["in_load"] += 1
    start = time.perf_counter()
    try:
        return first_call(self, *args, **kws)
    finally:
        state["in_load"] -= 1
        if outer:
            state["loads"] += time.perf_counter() - start
            state["called"] += 1
Dispatcher._compile_for_args = timed_first_call
class Count(event.Listener):
    def on_start(self, ev):
        state["compiled"] += 1
    def on_end(self, ev):
        pass
event.register("numba:compile", Count())
import voltarm.cli
with contextlib.redirect_stdout(io.StringIO()):
    status = voltarm.cli.main(sys.argv[1:])
assert status == 0, status
total = time.perf_counter() - t0
print(json.dumps({"total": total, "imports": state["imports"], "kernel_loads": state["loads"],
                  "rest": total - state["imports"] - state["loads"],
                  "kernels_called": state["called"], "kernels_compiled": state["compiled"]}))
"""


def _env(root: Path, **extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(root / "src")
    env.update(extra)
    return env


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _run(cmd: list[str], env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    res = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
    return res


def phases(run: list[str], env: dict[str, str], cwd: Path, repeat: int) -> dict[str, list[float]]:
    """Where the warm run ``run`` (``voltarm run ...`` arguments) goes, ``repeat`` times."""
    out: dict[str, list[float]] = collections.defaultdict(list)
    for _ in range(repeat):
        res = _run([sys.executable, "-c", PHASES_CHILD, *run], env, cwd)
        for key, value in json.loads(res.stdout.strip().splitlines()[-1]).items():
            out[key].append(float(value))
    return dict(out)


def _voltarm() -> list[str]:
    """``voltarm`` as ``python -m voltarm.cli``: what the console script runs, from the
    measured checkout (an environment's ``voltarm`` script names the entry point of the
    checkout it was installed from)."""
    return [sys.executable, "-m", "voltarm.cli"]


def _sweep_stats(folder: Path) -> dict[str, float]:
    recs = [json.loads(p.read_text()) for p in (folder / "points").glob("*.json")]
    by: dict[int, list[dict[str, Any]]] = collections.defaultdict(list)
    for r in recs:
        by[r["pid"]].append(r)
    first, gaps, overheads = [], [], []
    for rs in by.values():
        rs.sort(key=lambda r: r["started"])
        starts = [r["started"] for r in rs]
        if len(starts) > 1:
            first.append(starts[1] - starts[0])
        for a, b, r in zip(starts, starts[1:], rs[1:], strict=False):
            gaps.append(b - a)
            overheads.append(b - a - float(r.get("wall_time_s") or 0.0))
    return {
        "first_point": statistics.median(first) if first else float("nan"),
        "points_per_s": 1.0 / statistics.median(gaps[1:] or gaps) if gaps else float("nan"),
        "overhead": statistics.median(overheads[1:] or overheads) if overheads else float("nan"),
    }


class Checkout:
    """One checkout being measured: its temporary folder, its samples (wall and CPU seconds)
    and the load average at each."""

    def __init__(self, root: Path, tmp: Path, bytecode: bool) -> None:
        self.root, self.tmp = root, tmp
        self.voltarm = _voltarm()
        self.out: dict[str, Any] = {
            "root": str(root), "load_before": os.getloadavg()[0], "samples": {}, "cpu_samples": {},
            "loads": [], "bytecode": "compiled ahead" if bytecode else "as the environment does",
            "PYTHONDONTWRITEBYTECODE": os.environ.get("PYTHONDONTWRITEBYTECODE"),
        }  # fmt: skip
        config = str(root / "configs" / "scara_sim1.yaml")
        self.run = [*self.voltarm, "run", config, "--quiet", "--out", str(tmp / "runs")]
        self.bare = [*self.run, "--no-figures", "--no-playback"]
        spec = str(root / "configs" / "sweep_scara_jacobian.yaml")
        self.sweep = [*self.voltarm, "sweep", spec, "--workers", "2", "--quiet"]

    def env(self, caches: str) -> dict[str, str]:
        """The environment of a command, with the numba and URDF caches named ``caches``."""
        return _env(self.root, NUMBA_CACHE_DIR=str(self.tmp / f"numba-{caches}"),
                    VOLTARM_URDF_CACHE=str(self.tmp / f"urdf-{caches}"))  # fmt: skip

    def timed(self, key: str | None, cmd: list[str], env: dict[str, str]) -> float:
        """Run ``cmd``; its wall and CPU time (user + system) filed under ``key``."""
        cpu0, t0 = _children_cpu(), time.perf_counter()
        _run(cmd, env, self.tmp if key != "tests" else self.root)
        wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
        if key is not None:
            self.out["samples"].setdefault(key, []).append(wall)
            self.out["cpu_samples"].setdefault(key, []).append(cpu)
            self.out["loads"].append(os.getloadavg()[0])
        return wall

    def warm_round(self) -> None:
        """One of each warm measurement."""
        warm = self.env("warm")
        self.timed("warm_run", self.bare, warm)
        self.timed("warm_run_full", self.run, warm)
        self.timed("help", [*self.voltarm, "--help"], warm)
        self.timed("import_cli", [sys.executable, "-c", "import voltarm.cli"], warm)

    def sweep_round(self, i: int) -> None:
        """Sweep i (0: on an empty cache)."""
        folder = self.tmp / f"s{i}"
        self.timed("sweep_cold_total" if i == 0 else "sweep_warm_total",
                   [*self.sweep, "--out", str(folder)], self.env("sweep"))  # fmt: skip
        stats = _sweep_stats(folder / "sweep_scara_jacobian")
        samples = self.out["samples"]
        if i == 0:
            samples["sweep_cold_first_point"] = [stats["first_point"]]
        else:
            samples.setdefault("sweep_points_per_s", []).append(stats["points_per_s"])
            samples.setdefault("sweep_overhead", []).append(stats["overhead"])

    def finish(self) -> dict[str, Any]:
        """The measurements, with their medians."""
        out = self.out
        out["load_after"] = os.getloadavg()[0]
        out["median"] = {k: statistics.median(v) for k, v in out["samples"].items()}
        out["cpu"] = {k: statistics.median(v) for k, v in out["cpu_samples"].items()}
        return out


def measure(
    roots: list[Path], repeat: int, cold_repeat: int, tests: str | None, phase_runs: int = 0,
    sweeps: bool = True, bytecode: bool = True,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every measurement of the table (see the module docstring) of each checkout in ``roots``,
    taken in turn (a round of each measurement for every checkout, then the next round), so
    that all see the same load."""
    with tempfile.TemporaryDirectory() as tmp_name:
        checkouts = []
        for i, root in enumerate(roots):
            if bytecode:  # as pip install does
                _run([sys.executable, "-m", "compileall", "-q", str(root / "src")],
                     dict(os.environ), root)  # fmt: skip
            (Path(tmp_name) / str(i)).mkdir()
            checkouts.append(Checkout(root, Path(tmp_name) / str(i), bytecode))
        for i in range(cold_repeat):
            for c in checkouts:
                c.timed("first_run", c.bare, c.env(f"cold{i}"))
        for c in checkouts:
            c.timed(None, c.bare, c.env("warm"))  # fills the caches of the warm runs
        for _ in range(repeat):
            for c in checkouts:
                c.warm_round()
        for _ in range(phase_runs):
            for c in checkouts:
                got = phases(c.bare[len(c.voltarm) :], c.env("warm"), c.tmp, 1)
                for key, values in got.items():
                    c.out.setdefault("phases", {}).setdefault(key, []).extend(values)
        for i in range(1 + max(1, repeat // 2) if sweeps else 0):
            for c in checkouts:
                c.sweep_round(i)
        if tests is not None:
            cmd = [sys.executable, "-m", "pytest", *tests.split(), "-p", "no:cacheprovider"]
            for c in checkouts:
                c.timed("tests", cmd, _env(c.root))
                c.out["tests_command"] = "python -m pytest " + tests
        return [c.finish() for c in checkouts]


def _fmt(key: str, value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value:.2f} /s" if key == "sweep_points_per_s" else f"{value:.2f} s"


def _phase_cell(key: str, values: list[float] | None) -> str:
    if not values:
        return "-"
    median = statistics.median(values)
    if key.startswith("kernels_"):
        low, high = min(values), max(values)
        return f"{low:.0f}" if low == high else f"{low:.0f} to {high:.0f}"
    return f"{median:.2f} s"


def table(results: list[tuple[str, dict[str, Any]]]) -> str:
    head = "| what the user does | " + " | ".join(label for label, _ in results) + " |"
    lines = [head, "|---|" + "---|" * len(results)]
    for key, text in ROWS:
        cells = []
        for _, res in results:
            value = res["median"].get(key)
            n = len(res["samples"].get(key, []))
            cpu = res.get("cpu", {}).get(key)
            cells.append(_fmt(key, value) + (f", cpu {cpu:.2f} s" if cpu is not None else "")
                         + (f" (median of {n})" if n > 1 else ""))  # fmt: skip
        lines.append(f"| {text} | " + " | ".join(cells) + " |")
    if any("phases" in res for _, res in results):
        lines += ["", "| where a warm run goes (medians) | " + " | ".join(label for label, _
                  in results) + " |", "|---|" + "---|" * len(results)]  # fmt: skip
        for key, text in PHASE_ROWS:
            cells = [_phase_cell(key, res.get("phases", {}).get(key)) for _, res in results]
            lines.append(f"| {text} | " + " | ".join(cells) + " |")

    def load(res: dict[str, Any]) -> str:
        seen = res.get("loads") or [res["load_before"], res["load_after"]]
        return f"{min(seen):.1f} to {max(seen):.1f}"

    loads = ", ".join(f"{label}: {load(res)}" for label, res in results)
    lines.append(f"\nload average (1 min) at the measurements: {loads}")
    notes = {f"{label}: {res.get('bytecode', 'as the environment does')}" for label, res in results}
    lines.append("bytecode of the measured sources: " + ", ".join(sorted(notes)))
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, action="append",
                        help="checkout to measure (default: this one); give it again to measure "
                        "more, in turn")  # fmt: skip
    parser.add_argument("--repeat", type=int, default=5, help="runs of each warm measurement")
    parser.add_argument("--cold-repeat", type=int, default=3, help="first runs (empty caches)")
    parser.add_argument("--tests", help="also time the test suite with these pytest arguments")
    parser.add_argument(
        "--phases",
        type=int,
        default=0,
        metavar="N",
        help="N more warm runs, each in one process: where the time goes",
    )
    parser.add_argument("--no-sweeps", action="store_true", help="skip the sweeps")
    parser.add_argument(
        "--no-bytecode", action="store_true", help="do not compile the sources to bytecode first"
    )
    parser.add_argument("--json", type=Path, help="write the measurements here")
    parser.add_argument("--compare", nargs="+", type=Path, help="print the table of JSON files")
    args = parser.parse_args()
    if args.compare:
        results = []
        for path in args.compare:
            got = json.loads(path.read_text())
            for res in got if isinstance(got, list) else [got]:
                label = path.stem if not isinstance(got, list) else f"{path.stem}: {res['root']}"
                results.append((label, res))
    else:
        roots = [r.resolve() for r in args.root or [HERE]]
        measured = measure(roots, args.repeat, args.cold_repeat, args.tests, args.phases,
                           not args.no_sweeps, not args.no_bytecode)  # fmt: skip
        labels = [str(r) if len(roots) > 1 else r.name for r in roots]
        results = list(zip(labels, measured, strict=True))
        if args.json:  # one result, or a list of them
            args.json.write_text(json.dumps(measured if len(roots) > 1 else measured[0], indent=2))
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
