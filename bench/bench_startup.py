"""What the user waits for, end to end (issue 14): the first run after an install, a warm run
without and with figures and playback, ``voltarm --help``, ``import voltarm.cli``, a sweep's
workers, and the test suite.

Every command runs in a fresh process, from a temporary folder, as a user would type it. The
first run gets empty caches (numba's ``NUMBA_CACHE_DIR`` and voltarm's URDF cache point at new
temporary folders; numba honours ``NUMBA_CACHE_DIR`` whatever voltarm's version, so a checkout
from before the change is measured the same way). Medians of ``--repeat`` runs; the machine's
load average is printed with them, since shared machines make single timings noisy.

    python bench/bench_startup.py --json after.json                      # this checkout
    python bench/bench_startup.py --root /path/to/old/checkout --json before.json
    python bench/bench_startup.py --compare before.json after.json       # the table

``bench/results/startup_{before,after}.json`` are issue 14's measurements (before: the
checkout at 3f89613; after: this branch), on a 2-core machine shared with other jobs.
    python bench/bench_startup.py --tests="-q -n auto"                   # also the test suite

Not a test: timings depend on the machine.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import shutil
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


def _env(root: Path, **extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(root / "src")
    env.update(extra)
    return env


def _timed(cmd: list[str], env: dict[str, str], cwd: Path) -> float:
    t0 = time.perf_counter()
    res = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
    return elapsed


def _voltarm() -> list[str]:
    script = Path(sys.executable).parent / "voltarm"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "voltarm.cli"]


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


def measure(root: Path, repeat: int, cold_repeat: int, tests: str | None) -> dict[str, Any]:
    voltarm = _voltarm()
    config = str(root / "configs" / "scara_sim1.yaml")
    sweep_spec = str(root / "configs" / "sweep_scara_jacobian.yaml")
    out: dict[str, Any] = {"root": str(root), "load_before": os.getloadavg()[0], "samples": {}}
    samples: dict[str, list[float]] = out["samples"]
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        run = [*voltarm, "run", config, "--quiet", "--out", str(tmp / "runs")]
        for i in range(cold_repeat):
            cold = _env(root, NUMBA_CACHE_DIR=str(tmp / f"numba{i}"),
                        VOLTARM_URDF_CACHE=str(tmp / f"urdf{i}"))  # fmt: skip
            samples.setdefault("first_run", []).append(
                _timed([*run, "--no-figures", "--no-playback"], cold, tmp)
            )
        warm = _env(root, NUMBA_CACHE_DIR=str(tmp / "numba0"),
                    VOLTARM_URDF_CACHE=str(tmp / "urdf0"))  # fmt: skip
        _timed([*run, "--no-figures", "--no-playback"], warm, tmp)  # settle the caches
        for _ in range(repeat):
            samples.setdefault("warm_run", []).append(
                _timed([*run, "--no-figures", "--no-playback"], warm, tmp)
            )
            samples.setdefault("warm_run_full", []).append(_timed(run, warm, tmp))
            samples.setdefault("help", []).append(_timed([*voltarm, "--help"], warm, tmp))
            samples.setdefault("import_cli", []).append(
                _timed([sys.executable, "-c", "import voltarm.cli"], warm, tmp)
            )
        sweep = [*voltarm, "sweep", sweep_spec, "--workers", "2", "--quiet"]
        cold = _env(root, NUMBA_CACHE_DIR=str(tmp / "numba_sweep"),
                    VOLTARM_URDF_CACHE=str(tmp / "urdf_sweep"))  # fmt: skip
        samples["sweep_cold_total"] = [_timed([*sweep, "--out", str(tmp / "s0")], cold, tmp)]
        stats = _sweep_stats(tmp / "s0" / "sweep_scara_jacobian")
        samples["sweep_cold_first_point"] = [stats["first_point"]]
        samples["sweep_warm_total"] = []
        for i in range(max(1, repeat // 2)):
            folder = tmp / f"s{i + 1}"
            samples["sweep_warm_total"].append(_timed([*sweep, "--out", str(folder)], cold, tmp))
            stats = _sweep_stats(folder / "sweep_scara_jacobian")
            samples.setdefault("sweep_points_per_s", []).append(stats["points_per_s"])
            samples.setdefault("sweep_overhead", []).append(stats["overhead"])
        if tests is not None:
            cmd = [sys.executable, "-m", "pytest", *tests.split(), "-p", "no:cacheprovider"]
            samples["tests"] = [_timed(cmd, _env(root), root)]
            out["tests_command"] = "python -m pytest " + tests
        shutil.rmtree(tmp / "runs", ignore_errors=True)
    out["load_after"] = os.getloadavg()[0]
    out["median"] = {k: statistics.median(v) for k, v in samples.items()}
    return out


def _fmt(key: str, value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value:.2f} /s" if key == "sweep_points_per_s" else f"{value:.2f} s"


def table(results: list[tuple[str, dict[str, Any]]]) -> str:
    head = "| what the user does | " + " | ".join(label for label, _ in results) + " |"
    lines = [head, "|---|" + "---|" * len(results)]
    for key, text in ROWS:
        cells = []
        for _, res in results:
            value = res["median"].get(key)
            n = len(res["samples"].get(key, []))
            cells.append(_fmt(key, value) + (f" (median of {n})" if n > 1 else ""))
        lines.append(f"| {text} | " + " | ".join(cells) + " |")
    loads = ", ".join(
        f"{label}: {res['load_before']:.1f} -> {res['load_after']:.1f}" for label, res in results
    )
    lines.append(f"\nload average (1 min) before -> after each measurement: {loads}")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, default=HERE, help="checkout to measure")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each warm measurement")
    parser.add_argument("--cold-repeat", type=int, default=3, help="first runs (empty caches)")
    parser.add_argument("--tests", help="also time the test suite with these pytest arguments")
    parser.add_argument("--json", type=Path, help="write the measurements here")
    parser.add_argument("--compare", nargs="+", type=Path, help="print the table of JSON files")
    args = parser.parse_args()
    if args.compare:
        results = [(p.stem, json.loads(p.read_text())) for p in args.compare]
    else:
        res = measure(args.root.resolve(), args.repeat, args.cold_repeat, args.tests)
        if args.json:
            args.json.write_text(json.dumps(res, indent=2))
        results = [(args.root.name, res)]
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
