"""The check before a run against the run itself, on seeded setups (issue 17).

Each setup (``bench/check_setups.py``: the arm, the motor table, the gains, the sensor, a
payload the controller does not know, a start off the path, the task and the path) is written as
an experiment YAML into a temporary folder and run as a user runs it:
``python -m voltarm.cli run CONFIG --no-figures --no-playback --quiet --out TMP``, which checks
the loop first (``Experiment.check``, the verdict in ``summary.json``) and then simulates it.
The outcome is the run's status (``completed``, ``diverged``, ``failed``), or ``refused`` when
voltarm refuses the config at build (exit 2 without a run folder: an unstable explicit step, a
path outside the limits, ...). A start off the path needs the built experiment: the worker builds
it once (the Python API), puts the start ``start_offset_m`` away from the path's first point by
inverse kinematics and makes the path absolute.

Prints the table of verdict (rows) against outcome (columns) and every exit-0 verdict
(``stable``, ``marginal``) followed by a failed or diverged run, with its YAML; writes every
setup, its YAML, the check's findings and the run's metrics to ``--json``.

Run: ``PYTHONPATH=src python bench/check_vs_run.py --seed 2612 --n 240 --workers 2`` (the
record in ``bench/results/check_vs_run.json``: 240 setups, 6 s each, 28 min on 2 shared cores).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from check_setups import REPO, config_for, describe, draw_setup

VERDICTS = ("unstable", "at risk", "marginal", "stable", "-")
OUTCOMES = ("completed", "diverged", "failed", "refused")
EXIT_0 = ("stable", "marginal")
#: What a setup's record keeps of the check's ``summary.json`` entry.
CHECK_KEYS = ("verdict", "reason", "findings", "notes", "not_modelled",
              "spectral_radius_frozen", "spectral_radius_adaptive",
              "spectral_radius_adaptive_worst", "first_tick_voltage_ratio",
              "rehearsal_saturation", "premise_margin", "phase_lag_rad",
              "null_space_limit_margin")  # fmt: skip
CHECK_KEPT = tuple(k for k in CHECK_KEYS if k not in ("notes", "not_modelled"))


def _absolute_path(traj: dict[str, Any], offset: np.ndarray) -> dict[str, Any]:
    """A relative path's config moved by ``offset`` [m] (where the experiment placed it)."""
    out = dict(traj, relative=False)
    for key in ("center", "start", "end"):
        if key in out:
            out[key] = (np.asarray(out[key], dtype=float) + offset).round(9).tolist()
    if "points" in out:
        out["points"] = (np.asarray(out["points"], dtype=float) + offset).round(9).tolist()
    return out


def place_start(cfg: dict[str, Any], spec: dict[str, Any], folder: Path) -> str:
    """Move the start ``spec['start_offset_m']`` off the path (in place); what was done.

    Builds the experiment as configured, takes its start ``q0`` and the path's first point
    ``X_d(0)``, solves the inverse kinematics of ``X_d(0) + offset * direction`` from ``q0``
    (the direction, then its opposite, then half the offset), and writes that configuration as
    ``robot.initial.q`` with the path made absolute where the experiment had placed it (and a
    pose task's orientation that of ``q0``).
    """
    import pinocchio as pin

    from voltarm.config import load_config
    from voltarm.errors import VoltarmError
    from voltarm.experiment import Experiment
    from voltarm.robot import Task

    probe = folder / "probe.yaml"
    probe.write_text(yaml.safe_dump(cfg))
    exp = Experiment.build(load_config(probe))
    q_init = exp.x0[: exp.robot.nq]
    x_start = np.asarray(exp.trajectory(0.0)[0], dtype=float)
    d = np.asarray(spec["start_direction"], dtype=float)
    size = spec["start_offset_m"]
    for offset in (size * d, -size * d, 0.5 * size * d, -0.5 * size * d):
        try:
            q_off = Task(exp.robot).inverse_kinematics(x_start + offset, q_init)
        except VoltarmError:
            continue
        if cfg["trajectory"].get("relative"):
            shift = np.asarray(getattr(exp.trajectory, "offset", np.zeros(3)), dtype=float)
            cfg["trajectory"] = _absolute_path(cfg["trajectory"], shift)
        if cfg.get("task", {}).get("type") == "pose":
            rpy = np.degrees(pin.rpy.matrixToRpy(exp.robot.task_rotation(q_init)))
            cfg["task"]["orientation_rpy_deg"] = rpy.round(9).tolist()
        cfg["robot"] = dict(cfg["robot"], initial={"q": np.asarray(q_off).round(9).tolist()})
        return f"start {np.linalg.norm(offset) * 1e3:.3g} mm off the path"
    return "start on the path (no offset start within the limits)"


def _run_cli(config: Path, out: Path, timeout: float) -> tuple[int, str, str, float]:
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"), OPENBLAS_NUM_THREADS="1",
               OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")  # fmt: skip
    cmd = [sys.executable, "-m", "voltarm.cli", "run", str(config), "--no-figures",
           "--no-playback", "--quiet", "--out", str(out)]  # fmt: skip
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        return -1, "", f"timeout after {timeout:g} s", time.perf_counter() - t0
    return p.returncode, p.stdout, p.stderr, time.perf_counter() - t0


def _error_line(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.startswith("voltarm: error:")]
    if lines:
        return lines[-1].removeprefix("voltarm: error:").strip()
    tail = [ln for ln in stderr.splitlines() if ln.strip()]
    return tail[-1] if tail else ""


def run_setup(spec: dict[str, Any], duration: float, timeout: float) -> dict[str, Any]:
    """Write the setup's config, check and run it with the CLI; the setup's record."""
    from voltarm.errors import VoltarmError

    rec: dict[str, Any] = {"index": spec["index"], "spec": spec}
    cfg = config_for(spec, duration)
    rec["description"] = cfg["description"]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="check_vs_run_") as tmp:
        folder = Path(tmp)
        if spec["start_offset_m"] > 0:
            try:
                rec["start"] = place_start(cfg, spec, folder)
            except VoltarmError as exc:  # the config as drawn is refused: so is the run
                rec["start"] = f"not moved: the build refused the config ({exc})"
            if not rec["start"].endswith("mm off the path"):
                rec["description"] += f" [{rec['start']}]"
        config = folder / f"{cfg['name']}.yaml"
        text = yaml.safe_dump(cfg, sort_keys=False)
        config.write_text(text)
        rec["yaml"] = text
        rc, _, stderr, wall = _run_cli(config, folder / "runs", timeout)
        summaries = sorted((folder / "runs").glob("*/summary.json"))
        summary = json.loads(summaries[0].read_text()) if summaries else None
    rec.update(exit_code=rc, wall_time_s=round(wall, 1),
               setup_time_s=round(time.perf_counter() - t0 - wall, 1))  # fmt: skip
    if summary is None:
        rec["verdict"] = "-"
        rec["outcome"] = "refused" if rc == 2 else ("timeout" if rc == -1 else "error")
        rec["reason"] = _error_line(stderr)
        return rec
    check = summary.get("check") or {}
    rec["verdict"] = check.get("verdict", "-")
    rec["check"] = {k: check[k] for k in CHECK_KEYS if k in check}
    rec["outcome"] = summary["status"]
    rec["reason"] = summary.get("reason") or summary.get("error")
    for key in ("tracking_rms_last_half_m", "tracking_max_last_half_m", "saturation_fraction",
                "voltage_max_abs_after_100ms_v", "steps", "ticks_planned"):  # fmt: skip
        rec[key] = summary.get(key)
    rec["gains"] = summary.get("gains")
    return rec


def kept(rec: dict[str, Any]) -> dict[str, Any]:
    """What the JSON keeps of a record: not the drawn choices (``draw_setup(seed, index)``
    gives them again), the check's notes and what it does not model, nor the gains beyond kp,
    kd and alpha (``voltarm check`` on the YAML prints them all)."""
    out = {k: v for k, v in rec.items() if k != "spec"}
    if "check" in out:
        out["check"] = {k: v for k, v in out["check"].items() if k in CHECK_KEPT}
    if out.get("gains"):
        out["gains"] = {k: out["gains"][k] for k in ("kp", "kd", "alpha") if k in out["gains"]}
    return out


def table(records: list[dict[str, Any]]) -> str:
    """Verdict (rows) against outcome (columns), counts, in markdown."""
    outcomes = list(OUTCOMES) + sorted({r["outcome"] for r in records} - set(OUTCOMES))
    verdicts = [v for v in VERDICTS if any(r["verdict"] == v for r in records)]
    verdicts += sorted({r["verdict"] for r in records} - set(VERDICTS))
    lines = ["| verdict \\ outcome | " + " | ".join(outcomes) + " | total |",
             "|---" * (len(outcomes) + 2) + "|"]  # fmt: skip
    for v in verdicts:
        row = [sum(r["verdict"] == v and r["outcome"] == o for r in records) for o in outcomes]
        name = "(none: refused at build)" if v == "-" else v
        lines.append(f"| {name} | " + " | ".join(map(str, row)) + f" | {sum(row)} |")
    cols = [sum(r["outcome"] == o for r in records) for o in outcomes]
    lines.append("| total | " + " | ".join(map(str, cols)) + f" | {len(records)} |")
    return "\n".join(lines)


def misses(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Exit-0 verdicts (stable, marginal) followed by a failed or diverged run."""
    return [r for r in records if r["verdict"] in EXIT_0 and r["outcome"] in ("failed", "diverged")]


def _mm(x: Any) -> str:
    return "-" if x is None else f"{x * 1e3:.3g} mm"


def _line(r: dict[str, Any]) -> str:
    sat = r.get("saturation_fraction")
    return (f"[{r['index']:3d}] {r['verdict']:<9} -> {r['outcome']:<9} "
            f"rms2 {_mm(r.get('tracking_rms_last_half_m'))}, sat "
            f"{'-' if sat is None else f'{sat:.3f}'}, {r['wall_time_s']:g} s: {r['description']}"
            + (f" | {r['reason']}" if r.get("reason") else ""))  # fmt: skip


def _parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=2612, help="seed of the draw of the setups")
    p.add_argument("--n", type=int, default=60, help="number of setups")
    p.add_argument("--first", type=int, default=0, help="index of the first setup")
    p.add_argument("--duration", type=float, default=6.0, help="each run's duration [s]")
    p.add_argument("--workers", type=int, default=2, help="runs at once")
    p.add_argument("--timeout", type=float, default=3600.0, help="per run [s]")
    p.add_argument("--json", type=Path, default=REPO / "bench/results/check_vs_run.json",
                   help="where the records go")  # fmt: skip
    return p.parse_args()


def _commit() -> str:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True,
                             text=True, check=True)  # fmt: skip
        status = ["git", "-C", str(REPO), "status", "--porcelain", "src"]
        dirty = subprocess.run(status, capture_output=True, text=True, check=True).stdout.strip()
        return out.stdout.strip() + (" (src modified)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _write(args: argparse.Namespace, records: list[dict[str, Any]], wall: float) -> None:
    records = sorted(records, key=lambda r: r["index"])
    doc = {
        "what": "voltarm check verdict against the run's outcome (bench/check_vs_run.py)",
        "seed": args.seed, "n": args.n, "first": args.first, "duration_s": args.duration,
        "workers": args.workers, "voltarm_commit": _commit(),
        "host": f"{platform.node()}, {os.cpu_count()} CPUs", "wall_time_s": round(wall, 1),
        "table": table(records), "misses": [r["index"] for r in misses(records)],
    }  # fmt: skip
    head = json.dumps(doc, indent=1)[:-2]  # without the closing "\n}": one record a line
    body = ",\n".join(json.dumps(kept(r)) for r in records)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.json.with_suffix(".json.part")
    tmp.write_text(f'{head},\n "records": [\n{body}\n ]\n}}\n')
    tmp.replace(args.json)


def _finished(futures: list[Future[Any]], specs: list[dict[str, Any]]) -> Any:
    """(future, its setup) as each finishes."""
    of = {id(f): s for f, s in zip(futures, specs, strict=True)}
    for fut in as_completed(futures):
        yield fut, of[id(fut)]


def _record(fut: Future[Any], spec: dict[str, Any]) -> dict[str, Any]:
    """The setup's record, or (the bench itself failed on it) an ``error`` record."""
    try:
        return dict(fut.result())
    except Exception as exc:  # one setup's failure must not end the bench
        return {"index": spec["index"], "spec": spec, "description": describe(spec),
                "verdict": "-", "outcome": "error", "reason": f"bench: {exc!r}",
                "wall_time_s": 0.0}  # fmt: skip


def main() -> int:
    """Draw, check and run the setups; print the table and the misses; write the records."""
    args = _parse()
    indices = range(args.first, args.first + args.n)
    specs = [draw_setup(args.seed, i, args.duration) for i in indices]
    t0 = time.perf_counter()
    records: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(run_setup, s, args.duration, args.timeout) for s in specs]
        for fut, spec in _finished(futures, specs):
            rec = _record(fut, spec)
            records.append(rec)
            print(f"{len(records)}/{len(specs)} {_line(rec)}", flush=True)
            _write(args, records, time.perf_counter() - t0)  # partial results survive a stop
    wall = time.perf_counter() - t0
    _write(args, records, wall)
    records.sort(key=lambda r: r["index"])
    print(f"\n{len(records)} setups (seed {args.seed}), {args.duration:g} s each, "
          f"{wall / 60:.1f} min on {args.workers} workers\n")  # fmt: skip
    print(table(records))
    bad = misses(records)
    print(f"\nexit-0 verdicts followed by a failed or diverged run: {len(bad)}")
    for r in bad:
        print("\n" + _line(r) + "\n" + r["yaml"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
