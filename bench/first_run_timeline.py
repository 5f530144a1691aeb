"""Where a first run's time goes: which process compiles which kernel, and when.

One ``voltarm run`` on empty caches (numba's ``NUMBA_CACHE_DIR`` and voltarm's URDF cache in a
new temporary folder), as a user would type it, with a ``sitecustomize`` module that the
command and its worker (:mod:`voltarm.compile_ahead`) import at start-up: it logs numba's
compile events (``numba:compile``, sent only when a kernel is compiled, not when it is loaded
from the cache) with their times. Prints, for each process, its outermost compilations (the
kernels compiled inside them are counted in them) from the command's start, then the end of
the command.

    python bench/first_run_timeline.py                      # configs/scara_sim1.yaml
    python bench/first_run_timeline.py CONFIG --set duration=1
    VOLTARM_COMPILE_AHEAD=0 python bench/first_run_timeline.py   # one process, for comparison

Not a test: timings depend on the machine and its load (printed).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

SITECUSTOMIZE = """
import os, sys, time
_LOG = os.environ.get("VOLTARM_TIMELINE_LOG")
_ARGV = getattr(sys, "orig_argv", [])
_ROLE = ("worker" if any("voltarm.compile_ahead" in a for a in _ARGV)
         else "command" if "voltarm.cli" in _ARGV else "")
if _LOG and _ROLE:
    from numba.core import event
    _depth = [0]
    def _write(line):
        with open(_LOG, "a") as fh:
            fh.write(line + "\\n")
    class _Listener(event.Listener):
        def on_start(self, ev):
            _depth[0] += 1
            if _depth[0] == 1:
                name = ev.data["dispatcher"].py_func.__qualname__
                _write(f"{time.time()!r} {_ROLE} start {name}")
        def on_end(self, ev):
            if _depth[0] == 1:
                name = ev.data["dispatcher"].py_func.__qualname__
                _write(f"{time.time()!r} {_ROLE} end {name}")
            _depth[0] -= 1
    event.register("numba:compile", _Listener())
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default=str(HERE / "configs" / "scara_sim1.yaml"))
    parser.add_argument("--set", action="append", default=[], help="passed to voltarm run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="voltarm-timeline-") as tmp:
        folder = Path(tmp)
        (folder / "site").mkdir()
        (folder / "site" / "sitecustomize.py").write_text(SITECUSTOMIZE)
        log = folder / "timeline.log"
        env = dict(os.environ)
        env.pop("NUMBA_CACHE_DIR", None)
        env.update(
            NUMBA_CACHE_DIR=str(folder / "numba"), VOLTARM_URDF_CACHE=str(folder / "urdf"),
            VOLTARM_TIMELINE_LOG=str(log),
            PYTHONPATH=os.pathsep.join(
                [str(folder / "site"), str(HERE / "src")]
                + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
            ),
        )  # fmt: skip
        cmd = [sys.executable, "-m", "voltarm.cli", "run", args.config, "--quiet",
               "--no-figures", "--no-playback", "--out", str(folder / "runs")]  # fmt: skip
        for item in args.set:
            cmd += ["--set", item]
        load = os.getloadavg()[0]
        t0 = time.time()
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=folder)
        t1 = time.time()
        if res.returncode != 0:
            print(res.stderr[-3000:], file=sys.stderr)
            return res.returncode
        lines = log.read_text().splitlines() if log.exists() else []
    starts: dict[tuple[str, str], float] = {}
    rows = []
    for line in lines:
        stamp, role, what, name = line.split(" ", 3)
        if what == "start":
            starts[(role, name)] = float(stamp)
        else:
            begin = starts.pop((role, name), t0)
            rows.append((begin - t0, float(stamp) - t0, role, name))
    print(f"first run of {Path(args.config).name} on empty caches (load {load:.2f} at the start)")
    print(f"{'from [s]':>9} {'to [s]':>8} {'took [s]':>9}  process  kernel (with what it calls)")
    for begin, end, role, name in sorted(rows):
        print(f"{begin:9.2f} {end:8.2f} {end - begin:9.2f}  {role:<8} {name}")
    print(f"{t1 - t0:9.2f} s: the command ended")
    return 0


if __name__ == "__main__":
    sys.exit(main())
